"""Write settle.data (45 spheres on a grid, radii 0.03-0.035 m, 500 kg/m^3) for in.settle; then
run ``liggghts -in in.settle -log none -nocite`` here. Kept with the dumps it made."""
import numpy as np

rng = np.random.default_rng(7)
pos = np.array([[x, y, z] for z in (0.05, 0.13, 0.21, 0.29, 0.37)
                for y in (0.06, 0.15, 0.24) for x in (0.06, 0.15, 0.24)], dtype=float)
pos[:, :2] += rng.uniform(-0.01, 0.01, (len(pos), 2))
r = rng.uniform(0.030, 0.035, len(pos))
with open("settle.data", "w") as fh:
    fh.write(f"tests/data/liggghts/make_fixture.py\n\n{len(r)} atoms\n2 atom types\n\n")
    fh.write("0 0.3 xlo xhi\n0 0.3 ylo yhi\n0 0.6 zlo zhi\n\nAtoms\n\n")
    for k in range(len(r)):
        fh.write(f"{k + 1} 1 {2 * r[k]:.17g} 500 {pos[k, 0]:.17g} {pos[k, 1]:.17g} "
                 f"{pos[k, 2]:.17g}\n")
