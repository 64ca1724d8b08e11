"""The YADE scene of a coupled run: stones as YADE Polyhedra, the FEM interface as fixed
Polyhedra prisms under its triangles, walls as fixed slabs, and the engines; one call of
:meth:`YadeScene.step` is one YADE step, after which the nodal forces on the FEM are known.

FEM particles: each interface triangle becomes a prism of thickness t = factor sqrt(2 A) on its
inner side (our DEM's rule, without its trimming by the neighbouring face's plane at folds
sharper than 90 degrees), moved rigidly with its triangle every step: the rotation that takes
the triangle's reference frame (first edge, normal) to its current one, about its centroid. The
triangle's own strain (of the order of the FEM's strain, 1e-5 in the shipped scenarios) is not
applied to the prism. A contact's force on a prism reaches the FEM split barycentrically at the
contact centroid projected onto the triangle (clamped into the triangle); a twisting moment as
a couple of nodal forces that sum to zero.

Forces in N, lengths in m, time in s; global frame.
"""

import math

import numpy as np

from . import law


# Collision masks: YADE pairs two bodies when their masks share a bit, except two bodies of the
# same mask that shares a bit with the collider's avoidSelfInteractionMask. Stones meet stones,
# prisms and walls; prisms and walls (fixed) never meet each other, which would otherwise cost a
# narrow-phase test of every pair of neighbouring prisms every step.
STONE_MASK, FIXED_MASK, AVOID_MASK = 0b101, 0b110, 0b010


def _yade():
    import yade  # noqa: PLC0415 (only inside a run: --check must not need YADE)
    from yade import log, polyhedra_utils, wrapper  # noqa: PLC0415
    from yade import minieigenHP as me  # noqa: PLC0415

    # "Unhandled switch case:0, function do_intersect" is printed for every new pair
    # (YADE answers#3966) and means nothing.
    log.setDefaultLogLevel(log.ERROR)
    log.setLevel("Default", log.ERROR)
    return yade, polyhedra_utils, wrapper, me


def _frames(p):
    """Orthonormal frames (T, 3, 3) of triangles ``p`` (T, 3, 3): columns first edge, normal x edge, normal."""
    e1 = p[:, 1] - p[:, 0]
    n = np.cross(e1, p[:, 2] - p[:, 0])
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    n /= np.linalg.norm(n, axis=1)[:, None]
    return np.stack([e1, np.cross(n, e1), n], axis=2)


def _barycentric(p, tri):
    """Weights (3,) of the point of triangle ``tri`` (3, 3) nearest to the projection of ``p``:
    the plane's barycentric coordinates, negatives clamped to 0 and renormalised."""
    a, b, c = tri
    v0, v1, v2 = b - a, c - a, p - a
    d00, d01, d11 = v0 @ v0, v0 @ v1, v1 @ v1
    d20, d21 = v2 @ v0, v2 @ v1
    den = d00 * d11 - d01 * d01
    w1 = (d11 * d20 - d01 * d21) / den
    w2 = (d00 * d21 - d01 * d20) / den
    w = np.clip(np.array([1.0 - w1 - w2, w1, w2]), 0.0, None)
    return w / w.sum()


class YadeScene:
    """YADE's Omega set up for one run of ``cfg`` (cosim_yade.config.DemConfig) with the FEM
    interface ``coords`` (N, 3) and ``triangles`` (T, 3)."""

    def __init__(self, cfg, coords, triangles):
        yade, pu, w, me = _yade()
        self.me, self.w = me, w
        self.O = O = yade.Omega()
        O.reset()
        self.cfg = cfg
        self.per_contact = cfg.law == "per-contact"
        self.mats = {}
        for name, m in cfg.materials.items():
            # Same combination rules as ours: kn, and ks = kn ks_ratio, in series; tan(min phi).
            # With the per-contact law YADE's own shear is off (friction 0), ours is added.
            phi = 0.0 if self.per_contact else m.friction_angle
            self.mats[name] = O.materials.append(w.PolyhedraMat(young=m.kn, poisson=m.ks_ratio, frictionAngle=phi,
                                                                density=m.density, label=name))
        self.material_of = {}  # body id -> material name
        self.stones = []
        for s in cfg.stones:
            b = pu.polyhedra(O.materials[self.mats[s.material]], v=[me.Vector3(*p) for p in s.vertices],
                             fixed=s.fixed)
            b.mask = STONE_MASK
            i = O.bodies.append(b)
            b.state.vel = me.Vector3(*s.velocity)
            b.state.angVel = me.Vector3(*s.angular_velocity)
            self.stones.append(i)
            self.material_of[i] = s.material
        self.free = [i for i, s in zip(self.stones, cfg.stones) if not s.fixed]
        # FEM prisms.
        self.coords = np.asarray(coords, dtype=float)
        self.tris = np.asarray(triangles, dtype=np.int64)
        p = self.coords[self.tris]
        normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        area2 = np.linalg.norm(normal, axis=1)
        if not (area2 > 0).all():
            raise ValueError(f"interface triangle {int(np.flatnonzero(area2 <= 0)[0])} has no area")
        depth = cfg.fem_thickness_factor * np.sqrt(area2)
        inner = -(normal / area2[:, None]) * depth[:, None]
        self.prism_of = {}  # body id -> triangle index
        self.prisms = []
        fem_mat = O.materials[self.mats[cfg.fem_material]]
        for k in range(len(self.tris)):
            verts = np.vstack([p[k], p[k] + inner[k]])
            b = pu.polyhedra(fem_mat, v=[me.Vector3(*x) for x in verts], fixed=True)
            b.mask = FIXED_MASK
            i = O.bodies.append(b)
            self.prisms.append(i)
            self.prism_of[i] = k
            self.material_of[i] = cfg.fem_material
        self.ref_centroid = p.mean(axis=1)
        self.ref_frame = _frames(p)
        self.ref_pos = np.array([list(O.bodies[i].state.pos) for i in self.prisms])
        self.ref_ori = [O.bodies[i].state.ori for i in self.prisms]
        self._slabs(cfg, p)
        self.pairs = {(a, b): law.combine(cfg.materials[a], cfg.materials[b])
                      for a in cfg.materials for b in cfg.materials}
        self.history = {}
        self.contacts = []  # (triangle, force on the FEM (N), point (m), twisting moment (N m) about n)
        self.n_contacts = 0
        self.x = self.coords.copy()
        self.v = np.zeros_like(self.coords)
        self._hulls = {}  # world-frame planes of this step
        self._local_hulls = {}  # body-frame planes
        import __main__  # noqa: PLC0415 (PyRunner runs its command in __main__'s namespace)

        __main__.cosim_yade_contacts = self._contacts
        O.engines = [
            w.ForceResetter(),
            w.InsertionSortCollider([w.Bo1_Polyhedra_Aabb()], verletDist=0.0, avoidSelfInteractionMask=AVOID_MASK),
            w.InteractionLoop([w.Ig2_Polyhedra_Polyhedra_PolyhedraGeom()],
                              [w.Ip2_PolyhedraMat_PolyhedraMat_PolyhedraPhys()],
                              [w.Law2_PolyhedraGeom_PolyhedraPhys_Volumetric()]),
            w.PyRunner(command="cosim_yade_contacts()", iterPeriod=1, initRun=True),
            w.NewtonIntegrator(damping=cfg.damping, gravity=me.Vector3(*cfg.gravity)),
        ]

    def _slabs(self, cfg, p):
        """Walls and container faces as fixed boxes outside the domain, 20 scene sizes wide and deep."""
        _yade_, pu, _w, me = _yade()
        pts = np.vstack([np.vstack([s.vertices for s in cfg.stones]), p.reshape(-1, 3)])
        size = 20.0 * float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
        for s in cfg.walls:
            n = s.normal
            t1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
            t1 /= np.linalg.norm(t1)
            t2 = np.cross(n, t1)
            verts = [s.point + a * size * t1 + b * size * t2 - c * size * n
                     for a in (-1, 1) for b in (-1, 1) for c in (0, 1)]
            b = pu.polyhedra(self.O.materials[self.mats[s.material]], v=[me.Vector3(*x) for x in verts], fixed=True)
            b.mask = FIXED_MASK
            i = self.O.bodies.append(b)
            self.material_of[i] = s.material

    def critical_dt(self):
        """Our DEM's bound (dem-server/src/scene.rs, Scene::critical_dt) on YADE's stones:
        0.5 x min over free stones of 2/omega, omega^2 the largest of 2 kn A_f (1/m + max over the
        face's corners of (p x n)^T I^-1 (p x n)) over faces f flat on the stiffest partner, and
        2 (ks (1/m + r^2 / I_min) + k_t(A_max) / I_min) for shear and twist."""
        from scipy.spatial import ConvexHull  # noqa: PLC0415

        dt = math.inf
        for i in self.free:
            b = self.O.bodies[i]
            mine = self.cfg.materials[self.material_of[i]]
            kn = max(law.combine(mine, m).kn for m in self.cfg.materials.values())
            ks = max(law.combine(mine, m).ks for m in self.cfg.materials.values())
            v = np.array([list(x) for x in b.shape.v])  # principal frame, about the centroid
            inv_i = 1.0 / np.array(list(b.state.inertia))
            inv_m = 1.0 / b.state.mass
            hull = ConvexHull(v)
            faces = {}
            for s, eq in zip(hull.simplices, hull.equations):
                key = tuple(np.round(eq, 9))
                a = 0.5 * np.linalg.norm(np.cross(v[s[1]] - v[s[0]], v[s[2]] - v[s[0]]))
                area, corners = faces.get(key, (0.0, set()))
                faces[key] = (area + a, corners | set(int(c) for c in s))
            w2, a_max = 0.0, 0.0
            for key, (area, corners) in faces.items():
                n = np.array(key[:3])
                rot = max(float((np.cross(v[c], n) ** 2) @ inv_i) for c in corners)
                w2 = max(w2, 2.0 * kn * area * (inv_m + rot))
                a_max = max(a_max, area)
            r = float(np.linalg.norm(v, axis=1).max())
            w2 = max(w2, 2.0 * (ks * (inv_m + r * r * inv_i.max()) + law.twist_stiffness(ks, a_max) * inv_i.max()))
            if w2 > 0.0:
                dt = min(dt, 2.0 / math.sqrt(w2))
        return 0.5 * dt

    # ---- stepping -----------------------------------------------------------------------

    def set_surface(self, x, v):
        """Moves the prisms with the FEM nodes at ``x`` (m) moving at ``v`` (m/s), each (N, 3)."""
        me = self.me
        self.x, self.v = x, v
        p = x[self.tris]
        rot = _frames(p) @ self.ref_frame.transpose(0, 2, 1)
        centroid = p.mean(axis=1)
        pos = centroid + np.einsum("tij,tj->ti", rot, self.ref_pos - self.ref_centroid)
        vel = v[self.tris].mean(axis=1)
        for k, i in enumerate(self.prisms):
            st = self.O.bodies[i].state
            r = rot[k]
            st.pos = me.Vector3(*pos[k])
            st.ori = me.Quaternion(me.Matrix3(*r.ravel())) * self.ref_ori[k]
            st.vel = me.Vector3(*vel[k])
        self._hulls = {}

    def step(self, dt):
        """One YADE step of ``dt`` (s); afterwards :meth:`nodal_forces` holds its forces on the FEM."""
        self.O.dt = dt
        self.contacts = []
        self.O.step()

    def nodal_forces(self):
        """The force (N, (N, 3)) of the last step's contacts on each FEM node."""
        f = np.zeros_like(self.coords)
        for k, force, point, twist in self.contacts:
            nodes = self.tris[k]
            tri = self.x[nodes]
            f[nodes] += _barycentric(point, tri)[:, None] * force[None, :]
            if twist != 0.0:
                # A couple about the triangle's normal: f_i = M n x r_i / sum |r_i|^2, r_i from the centroid.
                n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
                n /= np.linalg.norm(n)
                r = tri - tri.mean(axis=0)
                f[nodes] += np.cross(twist * n, r) / float((r * r).sum())
        return f

    # ---- the contact hook (between YADE's InteractionLoop and its NewtonIntegrator) -----

    def _hull(self, i):
        """Face planes (F, 4) of body ``i`` in the world frame (n.x + d <= 0 inside), from its
        planes in its own frame, computed once."""
        h = self._hulls.get(i)
        if h is None:
            local = self._local_hulls.get(i)
            b = self.O.bodies[i]
            if local is None:
                local = self._local_hulls[i] = law.halfspaces(np.array([list(x) for x in b.shape.v]))
            q, pos = b.state.ori, np.array(list(b.state.pos))
            r = np.array([list(q.toRotationMatrix().row(k)) for k in range(3)])
            n = local[:, :3] @ r.T
            h = self._hulls[i] = np.hstack([n, (local[:, 3] - n @ pos)[:, None]])
        return h

    def _point_velocity(self, i, c):
        """Velocity (m/s) of body ``i`` at point ``c``: a stone's rigid motion, a prism's FEM nodes interpolated."""
        k = self.prism_of.get(i)
        if k is not None:
            nodes = self.tris[k]
            return _barycentric(c, self.x[nodes]) @ self.v[nodes]
        st = self.O.bodies[i].state
        return np.array(list(st.vel)) + law.cross(np.array(list(st.angVel)), c - np.array(list(st.pos)))

    def _contacts(self):
        """Adds our per-contact dashpot, shear and twist to YADE's normal forces (law = "per-contact"),
        and records each contact's force on the FEM prisms (both laws)."""
        me, O = self.me, self.O
        seen = set()
        n_contacts = 0
        for it in O.interactions:
            if not it.isReal:
                continue
            g = it.geom
            vol = g.penetrationVolume
            if not (g.equivalentPenetrationDepth > 1e-18 and vol > 0.0):
                continue
            a, b = it.id1, it.id2
            pa, pb = self.prism_of.get(a), self.prism_of.get(b)
            if pa is not None and pb is not None:
                continue
            n_contacts += 1
            n = np.array(list(g.normal))
            c = np.array(list(g.contactPoint))
            fn_yade = np.array(list(it.phys.normalForce))  # on body b
            if self.per_contact:
                key = (a, b)
                seen.add(key)
                h = self.history.get(key)
                if h is None:
                    h = self.history[key] = law.History()
                pair = self.pairs[(self.material_of[a], self.material_of[b])]
                ba, bb = O.bodies[a], O.bodies[b]
                ma = ba.state.mass if ba.dynamic else math.inf
                mb = bb.state.mass if bb.dynamic else math.inf
                m_eff = ma * mb / (ma + mb) if math.isfinite(ma) and math.isfinite(mb) else min(ma, mb)
                area = law.projected_area(self._hull(a), self._hull(b), c, n) if (pair.zeta > 0 or pair.ks > 0) else 0.0
                wa = np.array(list(ba.state.angVel)) if pa is None else np.zeros(3)
                wb = np.array(list(bb.state.angVel)) if pb is None else np.zeros(3)
                v_rel = self._point_velocity(b, c) - self._point_velocity(a, c)
                fe = float(np.linalg.norm(fn_yade))
                fn_mag, fs, twist = law.contact(fe, n, area, v_rel, wa + wb, wb - wa, pair, m_eff, O.dt, h)
                extra = (fn_mag - fe) * n + fs  # on body b, beyond YADE's kn V n
                for body, sign in ((b, 1.0), (a, -1.0)):
                    if (self.prism_of.get(body) is None) and O.bodies[body].dynamic:
                        arm = c - np.array(list(O.bodies[body].state.pos))
                        O.forces.addF(body, me.Vector3(*(sign * extra)))
                        O.forces.addT(body, me.Vector3(*(sign * (law.cross(arm, extra) + twist * n))))
                on_b = fn_yade + extra
            else:
                on_b = fn_yade + np.array(list(it.phys.shearForce))
                twist = 0.0
            if pb is not None:
                self.contacts.append((pb, on_b, c, twist))
            elif pa is not None:
                self.contacts.append((pa, -on_b, c, -twist))
        self.n_contacts = n_contacts
        if self.per_contact:
            for key in [k for k in self.history if k not in seen]:
                del self.history[key]

    # ---- monitors -----------------------------------------------------------------------

    def stone_measures(self):
        """(kinetic energy (J), largest speed (m/s), linear momentum (kg m/s)) of the free stones."""
        ke, vmax, p = 0.0, 0.0, np.zeros(3)
        for i in self.free:
            st = self.O.bodies[i].state
            v = np.array(list(st.vel))
            w_local = np.array(list(st.ori.conjugate() * st.angVel))
            inertia = np.array(list(st.inertia))
            ke += 0.5 * st.mass * float(v @ v) + 0.5 * float(inertia @ (w_local * w_local))
            vmax = max(vmax, float(np.linalg.norm(v)))
            p += st.mass * v
        return ke, vmax, p
