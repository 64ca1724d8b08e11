"""The per-contact part of the contact law that the YADE participant adds to YADE's own normal
force (law = "per-contact"): the normal dashpot, the incremental shear spring with its Coulomb cap,
and the twisting spring, each with its own history per contact. These are our DEM's rules
(dem-server/src/contact/law.rs, material.rs), evaluated on YADE's contact geometry (volume V,
centroid c, normal n towards body 2) and on the overlap's area projected on the normal, which
YADE does not compute (its equivalentCrossSection is V^(2/3)): it is found here by intersecting
the two bodies' half-spaces about YADE's centroid (scipy/qhull).

Forces in N, moments in N m, velocities in m/s, rad/s; global frame.
"""

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Pair:
    """Pair constants: kn (N/m^3) and ks (N/m) in series, tan(min phi), damping ratio zeta."""

    kn: float
    ks: float
    tan_phi: float
    zeta: float


def zeta_from_restitution(e):
    """Damping ratio giving restitution e for a linear spring-dashpot: -ln e / sqrt(pi^2 + ln^2 e)."""
    lg = math.log(e)
    return -lg / math.sqrt(math.pi * math.pi + lg * lg)


def combine(a, b):
    """Pair constants of materials ``a`` and ``b`` (cosim_yade.config.Material): stiffnesses in
    series, the smaller friction angle and restitution (as our DEM)."""

    def series(x, y):
        return x * y / (x + y) if x + y > 0.0 else 0.0

    es = [m.restitution for m in (a, b) if m.restitution is not None]
    return Pair(series(a.kn, b.kn), series(a.kn * a.ks_ratio, b.kn * b.ks_ratio),
                math.tan(min(a.friction_angle, b.friction_angle)),
                zeta_from_restitution(min(es)) if es else 0.0)


def cross(a, b):
    """a x b of two 3-vectors (numpy's cross costs microseconds of dispatch on vectors this small)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def halfspaces(vertices):
    """Face planes (F, 4) of the convex hull of ``vertices`` (m): rows (n, d) with n.x + d <= 0 inside."""
    from scipy.spatial import ConvexHull  # noqa: PLC0415

    return ConvexHull(vertices).equations


def projected_area(h1, h2, inside, normal):
    """Area (m^2) of the intersection of two convex bodies (half-spaces ``h1``, ``h2``) projected on
    the plane normal to ``normal``: half the sum of |a_f (n_f . normal)| over its faces.
    ``inside`` must lie strictly inside both (YADE's contact centroid does). 0 when the
    intersection is too thin for qhull."""
    from scipy.spatial import ConvexHull, HalfspaceIntersection  # noqa: PLC0415
    from scipy.spatial import QhullError  # noqa: PLC0415

    try:
        pts = HalfspaceIntersection(np.vstack([h1, h2]), np.asarray(inside, dtype=float)).intersections
        hull = ConvexHull(pts)
    except (QhullError, ValueError):
        return 0.0
    tri = pts[hull.simplices]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # 2 a_f n_f, outward
    return 0.25 * float(np.abs(cross @ np.asarray(normal)).sum())


@dataclass
class History:
    """What a contact remembers between steps: shear force on body 2 (N), the normal it was
    taken about, the twisting moment about it (N m)."""

    fs: np.ndarray = field(default_factory=lambda: np.zeros(3))
    normal: np.ndarray = field(default_factory=lambda: np.zeros(3))
    twist: float = 0.0
    active: bool = False


def twist_stiffness(ks, area):
    """ks A / (2 pi) (N m/rad): the shear spring spread evenly over a disc of area A."""
    return ks * area / (2.0 * math.pi)


def twist_cap(tan_phi, fn_mag, area):
    """(2/3) tan(phi) Fn sqrt(A/pi) (N m): a disc of area A in full slip under even pressure."""
    return 2.0 / 3.0 * tan_phi * fn_mag * math.sqrt(area / math.pi)


def contact(fn_elastic, n, area, v_rel, omega_sum, omega_rel, pair, m_eff, dt, h):
    """One step of our volumetric law on a contact: returns (Fn (N, magnitude), Fs (N, vector),
    twisting moment (N m, about n)) on body 2 and updates the history ``h``.

    ``fn_elastic`` = kn V (YADE's normal force), ``v_rel`` the velocity of body 2 relative to body 1
    at the centroid, ``omega_sum`` = omega_1 + omega_2, ``omega_rel`` = omega_2 - omega_1, ``m_eff`` the
    reduced mass (kg) for the dashpot c = 2 zeta sqrt(m_eff kn A)."""
    vn = float(v_rel @ n)
    fn_mag = fn_elastic
    if pair.zeta > 0.0:
        c = 2.0 * pair.zeta * math.sqrt(m_eff * pair.kn * area)
        fn_mag = max(fn_mag - c * vn, 0.0)
    if h.active:
        f = h.fs.copy()
        tilt = cross(h.normal, n)
        f -= cross(f, tilt)
        twist_axis = (0.5 * dt * float(h.normal @ omega_sum)) * h.normal
        f -= cross(f, twist_axis)
        fs = f - n * float(n @ f)
    else:
        fs = np.zeros(3)
    vt = v_rel - n * vn
    fs = fs - pair.ks * dt * vt
    cap = pair.tan_phi * fn_mag
    length = float(np.linalg.norm(fs))
    if length > cap:
        fs = fs * (cap / length) if length > 0.0 and cap > 0.0 else np.zeros(3)
    twist = h.twist if h.active else 0.0
    twist -= twist_stiffness(pair.ks, area) * dt * float(omega_rel @ n)
    tmax = twist_cap(pair.tan_phi, fn_mag, area)
    twist = min(max(twist, -tmax), tmax)
    h.fs, h.normal, h.twist, h.active = fs, n.copy(), twist, True
    return fn_mag, fs, twist
