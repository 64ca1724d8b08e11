"""OOFEM driven one explicit step at a time through its Python bindings (PyPI ``oofem``).

Forces reach OOFEM through ``oofem.Function`` subclasses (one per loaded dof) that read a numpy
array; one coupling step is one OOFEM step (``preInitializeNextStep``, ``giveNextStep``,
``initializeYourself``, ``solveYourselfAt``, ``updateYourself``). After the step at t_n, OOFEM's
VM_Total holds u_n and VM_Incremental u_{n+1} - u_n, so u_{n+1} = VM_Total + VM_Incremental and
the half-step velocity v_{n+1/2} = VM_Incremental / dt (m, m/s, global frame).
"""

import ctypes
import os

import numpy as np

from .oofem_input import write_input


class SolverError(Exception):
    """OOFEM failed (input, setup or a step); the message says which and why."""


class InjectedFailure(RuntimeError):
    """Raised inside OOFEM's force assembly on request (fem.inject_failure_at), for tests."""


def _load_oofem():
    import oofem  # noqa: PLC0415 (imported late: --check must not need it)

    return oofem


def make_force_function(oofem, owner):
    """The Function subclass whose value is the current force of one loaded dof (N)."""

    class ForceFn(oofem.Function):
        def __init__(self, num, dom, k):
            oofem.Function.__init__(self, num, dom)
            self.k = k

        def evaluateAtTime(self, t):
            if owner.fail_now:
                raise InjectedFailure(f"injected failure in the force assembly (fem.inject_failure_at = {owner.step})")
            return float(owner.forces_flat[self.k])

        def evaluateVelocityAtTime(self, t):
            return 0.0

        def evaluateAccelerationAtTime(self, t):
            return 0.0

        def giveClassName(self):
            return "ForceFn"

        def giveInputRecordName(self):
            return "ForceFn"

    return ForceFn


class OofemSolver:
    """One OOFEM NlDEIDynamic problem for ``model`` with time step ``dt`` (s); input in ``out_dir``."""

    def __init__(self, model, dt, out_dir, reduct=None):
        self.model = model
        self.dt = dt
        self.step = 0
        self.fail_now = False
        self.oofem = oofem = _load_oofem()
        loaded = model.loaded_nodes
        self.forces_flat = np.zeros(3 * len(loaded))
        self.coupling = None  # the coupling forces of the last step, (n_iface, 3) (N), or None
        path = os.path.join(out_dir, "oofem.in")
        n_bc = write_input(path, model, dt, reduct=reduct)
        cwd = os.getcwd()
        os.chdir(out_dir)  # OOFEM writes its output file next to the working directory
        try:
            dr = oofem.OOFEMTXTDataReader(path)
            self.pb = oofem.InstanciateProblem(dr, oofem.problemMode.processor, 0, None, False)
            if self.pb is None:
                raise SolverError(f"OOFEM could not instantiate the problem from {path}")
            self.domain = self.pb.giveDomain(1)
            ForceFn = make_force_function(oofem, self)
            self._keep = []
            for k in range(3 * len(loaded)):
                f = ForceFn(2 + k, self.domain, k)
                # setFunction hands the raw pointer to a C++ unique_ptr while Python owns it too:
                # keep one extra reference forever, so neither side frees it twice at exit.
                ctypes.pythonapi.Py_IncRef(ctypes.py_object(f))
                self._keep.append(f)
                self.domain.setFunction(2 + k, f)
            self.pb.checkProblemConsistency()
            self.pb.init()
            self.pb.postInitialize()
            self.pb.initMetaStepAttributes(self.pb.giveMetaStep(1))
            # OOFEM's step 0 only sets up (mass matrix, dt estimate): no dynamics.
            self.forces_flat[:] = model.prescribed_forces(0.0).ravel()
            self._advance()
            self.oofem_dt = self.ts.giveTimeIncrement()
        except RuntimeError as e:
            raise SolverError(f"OOFEM setup from {path} failed: {e}") from e
        finally:
            os.chdir(cwd)
        self.n_bc = n_bc
        self.dofs = oofem.IntArray([1, 2, 3])
        self.fa = oofem.FloatArray(3)
        self.iface_nodes = [self.domain.giveDofManager(int(a) + 1) for a in model.interface.mesh_nodes]
        self.all_nodes = None

    def _advance(self):
        pb = self.pb
        pb.preInitializeNextStep()
        self.ts = pb.giveNextStep()
        pb.initializeYourself(self.ts)
        pb.solveYourselfAt(self.ts)
        pb.updateYourself(self.ts)

    def advance(self, coupling, step, t):
        """One step from t_n = ``t`` (s) to t_n + dt under the prescribed forces at t_n (gravity,
        nodal and surface loads with their time functions, as the Rust FEM's central-difference
        step takes f_ext(t_n)) plus ``coupling`` (n_iface, 3) (N, or None: zero)."""
        self.step = step
        self.forces_flat[:] = self.model.prescribed_forces(t).ravel()
        f = self.forces_flat.reshape(-1, 3)
        self.coupling = coupling
        if coupling is not None:
            f[self.model.iface_in_loaded] += coupling
        self.fail_now = self.model.cfg.inject_failure_at == step
        try:
            self._advance()
        except RuntimeError as e:  # OOFEM's errors and InjectedFailure alike
            raise SolverError(f"OOFEM step {step} raised: {e}") from e
        finally:
            self.fail_now = False

    def _vector(self, node, mode):
        node.giveUnknownVector(self.fa, self.dofs, mode, self.ts, False)
        return (self.fa[0], self.fa[1], self.fa[2])

    def interface_state(self):
        """(u, v) at the new time level: displacements u_{n+1} (m) and half-step velocities
        v_{n+1/2} (m/s) of the interface nodes, each (n_iface, 3)."""
        vm = self.oofem.ValueModeType
        n = len(self.iface_nodes)
        total = np.empty((n, 3))
        inc = np.empty((n, 3))
        for i, node in enumerate(self.iface_nodes):
            total[i] = self._vector(node, vm.VM_Total)
            inc[i] = self._vector(node, vm.VM_Incremental)
        return total + inc, inc / self.dt

    def all_half_step_velocities(self):
        """v_{n+1/2} (m/s) of every mesh node: (N, 3)."""
        vm = self.oofem.ValueModeType.VM_Incremental
        if self.all_nodes is None:
            self.all_nodes = [self.domain.giveDofManager(a + 1) for a in range(len(self.model.nodes))]
        out = np.empty((len(self.all_nodes), 3))
        for i, node in enumerate(self.all_nodes):
            out[i] = self._vector(node, vm)
        return out / self.dt

    def displacements_of(self, nodes):
        """u_{n+1} (m) of the given mesh nodes: (len(nodes), 3)."""
        vm = self.oofem.ValueModeType
        out = np.empty((len(nodes), 3))
        for i, a in enumerate(nodes):
            node = self.domain.giveDofManager(int(a) + 1)
            out[i] = np.add(self._vector(node, vm.VM_Total), self._vector(node, vm.VM_Incremental))
        return out
