"""The participant's command line (PROTOCOL.md §1) and its process life: ``run(MyParticipant)``.

    PROGRAM --run ID --role fem|dem --config SCENARIO.toml --out DIR
    PROGRAM --role fem|dem --config SCENARIO.toml --check

Exit status: 0 after Stop (or a passing ``--check``); 1 when ``--check`` finds an error, the
services cannot be opened, or the run failed (the failure was reported as Failed first); 2 for a
bad command line.
"""

import argparse
import logging
import os
import sys
import traceback

from . import wire
from .errors import ConfigError, OrchestratorGone, ParticipantError
from .participant import Runner
from .wire import FailCode


def _parse(prog, role, argv):
    p = argparse.ArgumentParser(prog=prog, description=f"a {role} participant of a coupled run (PROTOCOL.md)")
    p.add_argument("--run", help="run id (1-64 characters from [A-Za-z0-9_-])")
    p.add_argument("--role", required=True, help=f"must be {role}")
    p.add_argument("--config", required=True, help=f"scenario file (TOML); its [{role}] table is read")
    p.add_argument("--out", help="output folder (exists already)")
    p.add_argument("--check", action="store_true", help=f"validate the [{role}] table only, touch no shared memory")
    # The transport options the orchestrator appends on a zenoh run (PROTOCOL.md §1), taken so
    # that such a run is refused with its reason rather than with an unknown option.
    p.add_argument("--transport", default="iceoryx2", help="iceoryx2 (the only one this kit speaks)")
    p.add_argument("--zenoh-connect", action="append", default=[], help=argparse.SUPPRESS)
    for opt in ("--zenoh-tls-ca", "--zenoh-tls-cert", "--zenoh-tls-key"):
        p.add_argument(opt, help=argparse.SUPPRESS)
    return p.parse_args(argv)


def _say(prog, text):
    print(f"{prog}: {text}", file=sys.stderr, flush=True)


def _redirect_stdout(path):
    """Sends the process's stdout (file descriptor 1, so a C++ solver's prints too) to ``path``."""
    sys.stdout.flush()
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 1)
    os.close(fd)


def run(cls, argv=None, *, prog=None, stdout_to=None, hard_exit=False):
    """Runs a participant of class ``cls`` (a :class:`FemParticipant` or :class:`DemParticipant`
    subclass, constructed without arguments once the services are open) with the command line
    ``argv`` (default ``sys.argv[1:]``); returns the exit status.

    ``stdout_to`` names a file in the output folder that takes the process's stdout (for solvers
    that print every step; our own messages go to stderr, the run's ``logs/<role>.log``).
    ``hard_exit`` ends the process with ``os._exit`` after everything of ours is closed, for
    solvers whose interpreter teardown crashes."""
    role = "fem" if cls.role == wire.ROLE_FEM else "dem"
    prog = prog or cls.name
    logging.basicConfig(stream=sys.stderr, level=logging.INFO, format=f"{prog}: %(message)s")
    args = _parse(prog, role, sys.argv[1:] if argv is None else argv)
    if args.role != role:
        _say(prog, f"--role {args.role}: this participant can only take the {role} role")
        return 2
    config = os.path.abspath(args.config)
    if args.check:
        try:
            cls.check(config)
        except ConfigError as e:
            _say(prog, str(e))
            return 1
        return 0
    if not args.run or not args.out:
        _say(prog, "--run and --out are required (or give --check)")
        return 2
    if args.transport != "iceoryx2":
        _say(prog, f"--transport {args.transport}: the Python kit speaks iceoryx2 only (shared memory, one "
                   "host); run this participant on the orchestrator's host with [simulation] transport = "
                   "\"iceoryx2\"")
        return 2
    if not (1 <= len(args.run) <= 64 and all(ch.isascii() and (ch.isalnum() or ch in "_-") for ch in args.run)):
        _say(prog, f"invalid run id '{args.run}': use 1 to 64 characters from [A-Za-z0-9_-]")
        return 2
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "pid"), "w", encoding="utf-8") as f:
        f.write(str(os.getpid()))
    if stdout_to:
        _redirect_stdout(os.path.join(out, stdout_to))
    status = _run(cls, role, args.run, config, out, prog)
    sys.stdout.flush()
    sys.stderr.flush()
    if hard_exit:
        os._exit(status)
    return status


def _run(cls, role, run_id, config, out, prog):
    from .transport import DemPorts, FemPorts  # noqa: PLC0415 (--check must not load iceoryx2)

    try:
        ports = (FemPorts if role == "fem" else DemPorts)(run_id)
    except Exception as e:  # noqa: BLE001 (no status publisher yet: all we can do is say why)
        _say(prog, f"cannot connect to run {run_id}: {e}")
        return 1
    runner = None
    status = 1
    try:
        runner = Runner(cls(), ports, run_id, config, out)
        status = runner.run()
    except ParticipantError as e:
        step = runner.step if runner else 0
        _say(prog, f"failed at step {step}: {e}")
        _report(ports, step, e.code, str(e), prog)
    except OrchestratorGone as e:
        _say(prog, f"the orchestrator is gone ({e}); exiting")
    except Exception as e:  # noqa: BLE001 (any other error is reported as Internal)
        traceback.print_exc()
        step = runner.step if runner else 0
        _report(ports, step, FailCode.INTERNAL, f"internal error at step {step}: {type(e).__name__}: {e}", prog)
    if runner is not None:
        try:
            runner.finish()
        except Exception as e:  # noqa: BLE001 (closing must not mask the run's outcome)
            _say(prog, f"closing the outputs failed: {e}")
    try:
        ports.close()
    except Exception as e:  # noqa: BLE001
        _say(prog, f"releasing the ports failed: {e}")
    return status


def _report(ports, step, code, message, prog):
    """Failed{code, step, message}; best effort (the ports may be broken)."""
    try:
        ports.send_status(wire.FAILED, step=step, code=code, message=message)
    except Exception as e:  # noqa: BLE001 (reporting must not mask the original error)
        _say(prog, f"could not report the failure: {e}")
