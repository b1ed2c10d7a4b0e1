"""Reading the analytic quantities off a sampled run (docs/formulas.md, "Analytic impacts").

Units: SI (s, m, m/s). Each reading is exact for the discrete trajectory, or of a stated order
in the sample spacing, so that what the study measures is the integrator's error.
"""

import numpy as np


def free_flight_zero(t, h, dhdt):
    """Time at which a free-flight line through (t, h) of slope ``dhdt`` crosses h = 0."""
    return t - h / dhdt


def contact_times(t, h):
    """Start and end of the (single) contact of sampled overlaps ``h`` at times ``t``: zero
    crossings of h, linearly interpolated between samples (error O(dt^2) at the end, where h
    is curved; :func:`free_flight_zero` is exact where the motion outside contact is free)."""
    on = np.flatnonzero(h > 0.0)
    if not (on.size and on[0] > 0 and on[-1] < len(h) - 1):
        raise ValueError("the contact is not resolved by the samples")
    a, b = on[0], on[-1]
    t_on = t[a - 1] + (t[a] - t[a - 1]) * (-h[a - 1]) / (h[a] - h[a - 1])
    t_off = t[b] + (t[b + 1] - t[b]) * h[b] / (h[b] - h[b + 1])
    return t_on, t_off


def parabola_peak(h):
    """Largest value of a sampled smooth curve: the vertex of the parabola through the
    largest sample and its neighbours (error O(dt^3))."""
    k = int(np.argmax(h))
    y0, y1, y2 = h[k - 1], h[k], h[k + 1]
    return y1 + (y2 - y0) ** 2 / (8.0 * (2.0 * y1 - y0 - y2))


def hermite_peak(t, h, dhdt):
    """Largest value of a curve sampled with its derivative: the maximum of the cubic
    Hermite interpolant between the two samples where ``dhdt`` turns from positive to
    non-positive (error O(dt^4)). Returns ``(t_peak, h_peak)``."""
    t, h, d = map(np.asarray, (t, h, dhdt))
    k = np.flatnonzero((d[:-1] > 0.0) & (d[1:] <= 0.0))
    if not k.size:
        raise ValueError("no maximum between the samples")
    k = int(k[0])
    dt = t[k + 1] - t[k]
    y0, y1, m0, m1 = h[k], h[k + 1], d[k] * dt, d[k + 1] * dt
    # p(s) = a s^3 + b s^2 + m0 s + y0 on s in [0, 1]
    a = 2.0 * y0 + m0 - 2.0 * y1 + m1
    b = -3.0 * y0 - 2.0 * m0 + 3.0 * y1 - m1
    roots = np.roots([3.0 * a, 2.0 * b, m0])
    s = [r.real for r in roots if abs(r.imag) < 1e-12 and -1e-9 <= r.real <= 1.0 + 1e-9]
    s = min(s, key=lambda x: abs(x - 0.5)) if s else (0.0 if y0 > y1 else 1.0)
    return t[k] + s * dt, ((a * s + b) * s + m0) * s + y0
