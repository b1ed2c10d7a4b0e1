"""Conservation laws over many-body runs: linear and angular momentum of colliding spheres
with friction and damping, and total (kinetic + elastic) energy of an undamped, frictionless
gas of spheres in a closed box."""

import itertools

import numpy as np
import pytest

SCHEMES = ["gear5", "verlet"]
CORNERS = np.array(list(itertools.product((0.0, 1.0), repeat=3)))


def momenta(e):
    """Linear momentum and angular momentum about the origin, sum m x × v + I w (I = 2/5 m R^2)."""
    inertia = 0.4 * e.particles.mass * e.particles.radius ** 2
    p = (e.particles.mass[:, None] * e.particles.vel).sum(axis=0)
    l_orbit = (e.particles.mass[:, None] * np.cross(e.particles.pos, e.particles.vel)).sum(axis=0)
    return p, l_orbit + (inertia[:, None] * e.particles.omega).sum(axis=0)


def new_contacts(seen):
    """Probe helper: the number of contacts present now but not at the previous sample."""
    def count(e):
        c = e.contacts()
        now = set(zip(c["contact_first"].tolist(), c["contact_second"].tolist()))
        fresh = len(now - seen)
        seen.clear()
        seen.update(now)
        return fresh
    return count


@pytest.mark.parametrize("scheme", SCHEMES)
def test_momentum_of_colliding_cluster(explicit_scene, sample_run, scheme):
    """Equal and opposite contact forces with consistent torques conserve P and L (orbit + spin)."""
    rng = np.random.default_rng(11)
    centre = np.array([0.1, -0.05, 0.07])       # off the origin: orbital terms matter
    position = centre + (CORNERS - 0.5) * 0.09 + rng.uniform(-0.01, 0.01, (8, 3))
    radius = rng.uniform(0.030, 0.035, 8)
    velocity = -8.0 * (position - centre) + rng.normal(0.0, 0.2, (8, 3))
    spin = rng.normal(0.0, 20.0, (8, 3))
    sc = explicit_scene(position, radius, velocity=velocity, angular_velocity=spin,
                        contact={"alpha": 1, "friction": 0.3, "damping_normal": 60.0,
                                 "damping_tangential": 10.0},
                        integrator={"scheme": scheme})
    fresh = new_contacts(set())
    eng, rows = sample_run(sc, 0.15, every=1e-3, probe=lambda e: (*momenta(e), fresh(e), e.ke))
    p = np.array([r[0] for r in rows])
    L = np.array([r[1] for r in rows])
    n_contacts = sum(r[2] for r in rows)
    assert n_contacts >= 6                          # the spheres did collide, several times
    assert rows[-1][3] < 0.8 * rows[0][3]           # and damping/friction did work

    # scales: sum of |m v| and of |m x × v| + |I w| at the start
    mass, inertia = eng.particles.mass, 0.4 * eng.particles.mass * eng.particles.radius ** 2
    p_scale = (mass * np.linalg.norm(velocity, axis=1)).sum()
    l_scale = ((mass * np.linalg.norm(np.cross(position, velocity), axis=1)).sum()
               + (inertia * np.linalg.norm(spin, axis=1)).sum())
    assert np.abs(p - p[0]).max() < 1e-12 * p_scale
    # Verlet keeps L exactly (x_{n+1} x v_{n+1/2} = x_n x v_{n+1/2}); Gear-5's predictor-corrector
    # does not have L as a discrete invariant: its error is a truncation error (converging with dt)
    l_tol = {"verlet": 1e-12, "gear5": 1e-6}[scheme]
    assert np.abs(L - L[0]).max() < l_tol * l_scale


def elastic_energy(e, kn_coef, upper):
    """Hooke elastic energy (J): sum over contacts of k h^2/2 with k = kn_coef R_ij, h from the
    positions (walls: R_ij = R, planes of the box [0, upper]^3)."""
    c = e.contacts()
    energy = 0.0
    for a, b in zip(c["contact_first"], c["contact_second"]):
        ra = e.particles.radius[a]
        if b >= 0:
            rb = e.particles.radius[b]
            h = ra + rb - np.linalg.norm(e.particles.pos[a] - e.particles.pos[b])
            r_ij = ra * rb / (ra + rb)
        else:
            wall = -1 - b                       # x_min, x_max, y_min, y_max, z_min, z_max
            axis = wall // 2
            dist = e.particles.pos[a, axis] if wall % 2 == 0 else upper - e.particles.pos[a, axis]
            h, r_ij = ra - dist, ra
        assert h > 0.0
        energy += 0.5 * kn_coef * r_ij * h * h
    return energy


@pytest.mark.parametrize("scheme", SCHEMES)
def test_energy_of_elastic_gas_in_a_box(explicit_scene, sample_run, scheme):
    """Without damping and friction, kinetic + elastic energy (k h^2/2 per contact) is constant
    (to 0.1 % over 1 s at dt = 0.01 t_c; at Gear-5's default 0.04 it drifts 0.24 %, the
    accuracy the error-vs-run-time study trades for a 4x larger step)."""
    rng = np.random.default_rng(7)
    side = 0.3
    position = 0.075 + CORNERS * 0.15 + rng.uniform(-0.02, 0.02, (8, 3))
    radius = rng.uniform(0.030, 0.035, 8)
    velocity = rng.normal(0.0, 0.6, (8, 3))
    sc = explicit_scene(position, radius, velocity=velocity,
                        box={"lower": [0.0, 0.0, 0.0], "upper": [side] * 3,
                             "walls": ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"]},
                        contact={"alpha": 1, "friction": 0.0, "damping_normal": 0.0,
                                 "damping_tangential": 0.0},
                        integrator={"scheme": scheme, "dt_fraction": 0.01})
    mat = sc.material
    kn_coef = 2.0 / 3.0 * mat.youngs_modulus / (1.0 - mat.poisson_ratio ** 2)
    fresh = new_contacts(set())
    _, rows = sample_run(sc, 1.0, every=1e-3,
                         probe=lambda e: (e.ke + elastic_energy(e, kn_coef, side), fresh(e)))
    energy = np.array([r[0] for r in rows])
    assert sum(r[1] for r in rows) >= 40           # many sphere-sphere and wall collisions
    e0 = 0.5 * (sc.material.density * 4.0 / 3.0 * np.pi * radius ** 3
                * (velocity ** 2).sum(axis=1)).sum()
    assert energy[0] == pytest.approx(e0, rel=1e-12)
    assert np.abs(energy - e0).max() < 1e-3 * e0
