"""Run stepwise's programs for tests without paying their imports every time.

A server process imports what the programs import (torch and its compiler front end, which torch's
optimizers load on first use, MuJoCo, dm_control's soccer, Hydra and its plugins, Optuna), compiles
the soccer scenes every env preset plays (envs/batch_backend.py's cache of them) and then,
per command, forks a child that runs the program as `python <script> <args>` would: its own process
with its own pid, exit status, argv, working directory, environment, stdout and stderr, its
non-daemon threads joined and its exit handlers run at the end. Only the imports and the compiled
scenes (read, never stepped) are shared, and the server never runs a torch operation or starts a
thread, so forking it is safe. The imports are about 5 s of every run.py's start-up here, and
each scene about 0.5 s. tests/cli.py's `run` and tests/test_readme.py use it, and `start` for a run
a test signals or kills while it runs (from a second server, which does not wait for it). `python()`
is an executable for a script a test runs that starts the programs itself (continue_studies.sh's PY):
a third server, on a Unix socket, runs each of its invocations with the invoker's own stdio.

Commands that need another GL backend than MUJOCO_GL=disable (rendering) run as real processes.
"""
from __future__ import annotations

import json
import os
import select
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _child(req: dict) -> None:
    """In the forked child: become `python <argv...>` (a script, -m module or -c code) in req's cwd
    and environment, then exit."""
    import atexit
    import runpy
    import signal
    import threading
    import traceback
    code = 1
    try:
        # Ctrl-C as in a python started from a terminal: a suite started in the background
        # (`nohup pytest &`) inherits SIGINT ignored, and a run must not inherit that from it
        signal.signal(signal.SIGINT, signal.default_int_handler)
        os.chdir(req["cwd"])
        os.environ.clear()
        os.environ.update(req["env"])
        tempfile.tempdir = None  # the temp dir from this environment's TMPDIR, as a new process finds it
        if "fds" in req:  # a python() client's own stdin, stdout and stderr
            for fd, passed in enumerate(req["fds"]):
                os.dup2(passed, fd)
        else:
            for fd, path, mode in ((0, os.devnull, os.O_RDONLY), (1, req["stdout"], os.O_WRONLY),
                                   (2, req["stderr"], os.O_WRONLY)):
                os.dup2(os.open(path, mode), fd)
        argv = req["argv"]
        if argv[0] == "-c":
            sys.argv, sys.path[0] = ["-c", *argv[2:]], ""
            exec(compile(argv[1], "<string>", "exec"), {"__name__": "__main__", "__builtins__": __builtins__})
        elif argv[0] == "-m":
            sys.argv, sys.path[0] = [argv[1], *argv[2:]], os.getcwd()
            runpy.run_module(argv[1], run_name="__main__", alter_sys=True)
        else:
            sys.argv, sys.path[0] = list(argv), os.path.dirname(os.path.abspath(argv[0]))
            runpy.run_path(argv[0], run_name="__main__")
        code = 0
    except SystemExit as e:
        if e.code is None or isinstance(e.code, int):
            code = e.code or 0
        else:
            print(e.code, file=sys.stderr)
    except BaseException:
        traceback.print_exc()
    finally:
        try:  # as the interpreter ends: non-daemon threads, then exit handlers, then the buffers
            threading._shutdown()
            atexit._run_exitfuncs()
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)


def _imports() -> None:
    os.environ["MUJOCO_GL"] = "disable"
    import torch  # noqa: F401
    import torch._dynamo  # noqa: F401  (what torch.optim imports on an optimizer's first construction)
    import mujoco  # noqa: F401
    import optuna  # noqa: F401
    import hydra  # noqa: F401
    from dm_control.locomotion import soccer  # noqa: F401
    import matplotlib  # noqa: F401  (compare.py's plots, with the Agg backend it selects itself)
    import scipy.stats  # noqa: F401
    # Hydra's plugin discovery, which imports every launcher and sweeper (SQLAlchemy with Optuna's
    # storages, and the project's sweeps/): about 0.6 s of every run.py. The project's other modules
    # are left to each program, as in a fresh process (a registry filled before an import is read,
    # as tests/test_curricula.py's new promotion rule is, needs that order)
    from hydra.core.plugins import Plugins
    Plugins.instance()
    # the scenes of the shipped scenarios compiled (0, 1 and 2 defenders: every env preset's model),
    # which each run's environments would otherwise build and compile again (about 0.5 s each;
    # envs/batch_backend.py keeps them by model_key). envs and opponents are imported for it; no
    # test registers into their registries before a program reads them
    from envs.batch_backend import _template
    from envs.config import EnvConfig
    for defenders in (0, 1, 2):
        _template(EnvConfig(defenders=defenders))


def serve() -> None:
    """The server's loop: a JSON request per line on stdin; replies "<pid>" then "<exit status>"."""
    _imports()
    out = sys.stdout
    for line in sys.stdin:
        req = json.loads(line)
        pid = os.fork()
        if pid == 0:
            _child(req)
        out.write(f"{pid}\n")
        out.flush()
        _, status = os.waitpid(pid, 0)
        out.write(f"{os.waitstatus_to_exitcode(status)}\n")
        out.flush()


def _ended(running: dict) -> list:
    """The children of running (pid -> whom to tell) that have ended, taken out of it: (whom, exit status) each."""
    out = []
    for pid in list(running):
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            out.append((running.pop(pid), os.waitstatus_to_exitcode(status)))
    return out


def serve_started() -> None:
    """start()'s server: replies "<pid>" at once and goes on reading requests; each child's exit
    status goes to its request's "status" file when the child ends (polled, so no thread)."""
    _imports()
    out, buf, running = sys.stdout, b"", {}
    while True:
        if select.select([0], [], [], 0.02)[0]:
            data = os.read(0, 65536)
            if not data:
                return
            buf += data
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                req = json.loads(line)
                pid = os.fork()
                if pid == 0:
                    _child(req)
                running[pid] = req["status"]
                out.write(f"{pid}\n")
                out.flush()
        for path, code in _ended(running):  # written whole, then renamed: a poll never reads half of it
            try:
                Path(path + ".tmp").write_text(str(code))
                os.replace(path + ".tmp", path)
            except OSError:  # the test let go of its handle (its folder is gone): nobody asks
                pass


def serve_socket(path: str) -> None:
    """python()'s server: on a Unix socket, a client's request line with its stdin, stdout and
    stderr; replies "<pid>" at once and "<exit status>" when the child ends (polled, so no thread)."""
    import socket
    _imports()
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(16)
    print("ready", flush=True)
    running = {}  # pid -> the client's connection
    while True:
        ready = select.select([listener, sys.stdin], [], [], 0.02)[0]
        if sys.stdin in ready:
            return  # end of input: the test process let go of the server
        if listener in ready:
            conn, _ = listener.accept()
            data, fds, _, _ = socket.recv_fds(conn, 1 << 20, 3)
            while not data.endswith(b"\n"):
                data += conn.recv(1 << 20)
            pid = os.fork()
            if pid == 0:
                listener.close()
                _child({**json.loads(data), "fds": fds})
            for fd in fds:
                os.close(fd)
            conn.sendall(f"{pid}\n".encode())
            running[pid] = conn
        for conn, code in _ended(running):
            try:
                conn.sendall(f"{code}\n".encode())
            except OSError:  # the client is gone (killed): nobody asks
                pass
            conn.close()


def client(path: str) -> None:
    """A python() executable's body: its argv, working directory, environment and stdio run as
    `python <argv...>` by the server at path; signals are passed on, and its exit status is the child's."""
    import signal
    import socket
    if os.environ.get("MUJOCO_GL", "disable") != "disable":  # the server's imports chose no GL: a real python
        os.execv(sys.executable, [sys.executable, *sys.argv[1:]])
    conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    conn.connect(path)
    req = {"argv": sys.argv[1:], "cwd": os.getcwd(), "env": dict(os.environ)}
    socket.send_fds(conn, [(json.dumps(req) + "\n").encode()], [0, 1, 2])
    replies = conn.makefile()
    pid = int(replies.readline())
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, lambda sig, _: os.kill(pid, sig))
    code = int(replies.readline())
    if code < 0:  # killed by a signal: so is this process, as the caller would see of a real python
        signal.signal(-code, signal.SIG_DFL)
        os.kill(os.getpid(), -code)
    sys.exit(code)


class Started:
    """What start() gives: a running program with subprocess.Popen's poll, wait, send_signal, kill,
    returncode and communicate (its stdout and stderr, always captured)."""

    def __init__(self, pid: int, tmp: tempfile.TemporaryDirectory, argv):
        self.pid, self.returncode, self.args, self._tmp = pid, None, [sys.executable, *argv], tmp

    def poll(self):
        if self.returncode is None:
            text = Path(self._tmp.name, "status").read_text()
            self.returncode = int(text) if text else None
        return self.returncode

    def wait(self, timeout=None):
        import time
        deadline = None if timeout is None else time.time() + timeout
        while self.poll() is None:
            if deadline is not None and time.time() > deadline:
                raise subprocess.TimeoutExpired(self.args, timeout)
            time.sleep(0.02)
        return self.returncode

    def send_signal(self, sig) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(9)

    def communicate(self, timeout=None):
        self.wait(timeout)
        return tuple(Path(self._tmp.name, k).read_text(errors="replace") for k in ("stdout", "stderr"))


class _Client:
    """A server of this module, one per test process and class, started on first use."""
    proc = None
    flags: tuple = ()  # the server's command-line flags

    @classmethod
    def _send(cls, argv, cwd, env, folder: str, names: tuple) -> tuple:
        """Ask for `python <argv...>`, its files (empty until it writes them) in folder; (pid, paths)."""
        if cls.proc is None or cls.proc.poll() is not None:
            cls.proc = subprocess.Popen([sys.executable, "-m", "tests.forkserver", *cls.flags], cwd=ROOT,
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                        env={**os.environ, "MUJOCO_GL": "disable"})
        paths = {k: os.path.join(folder, k) for k in names}
        for path in paths.values():
            open(path, "w").close()
        cls.proc.stdin.write(json.dumps({"argv": list(argv), "cwd": str(cwd), "env": dict(env), **paths}) + "\n")
        cls.proc.stdin.flush()
        return int(cls.proc.stdout.readline()), paths


class Server(_Client):
    """run()'s server: it replies with the pid, then with the exit status when the child ends."""
    proc = None

    @classmethod
    def run(cls, argv, cwd, env, timeout) -> subprocess.CompletedProcess:
        with tempfile.TemporaryDirectory() as tmp:
            pid, paths = cls._send(argv, cwd, env, tmp, ("stdout", "stderr"))
            if not select.select([cls.proc.stdout], [], [], timeout)[0]:
                os.kill(pid, 9)
                cls.proc.stdout.readline()
                raise subprocess.TimeoutExpired(argv, timeout)
            code = int(cls.proc.stdout.readline())
            text = {k: Path(p).read_text(errors="replace") for k, p in paths.items()}
        return subprocess.CompletedProcess([sys.executable, *argv], code, text["stdout"], text["stderr"])


class StartServer(_Client):
    """start()'s server (serve_started): it replies with the pid only."""
    proc = None
    flags = ("--started",)

    @classmethod
    def start(cls, argv, cwd, env) -> Started:
        tmp = tempfile.TemporaryDirectory()
        pid, _ = cls._send(argv, cwd, env, tmp.name, ("stdout", "stderr", "status"))
        return Started(pid, tmp, argv)


def start(argv, cwd=ROOT, env=None) -> Started:
    """`python <argv...>` started in cwd with env and left running, as subprocess.Popen would (for
    tests that signal or kill a run), forked from a server that has done the imports."""
    env = dict(os.environ if env is None else env)
    assert env.get("MUJOCO_GL", "disable") == "disable", "a run that renders starts as a real process"
    return StartServer.start(argv, cwd, env)


class Python:
    """python(): a socket server (serve_socket) and the executable that asks it."""
    proc = None
    folder = None

    @classmethod
    def executable(cls) -> str:
        if cls.proc is None or cls.proc.poll() is not None:
            import atexit
            import shutil
            cls.folder = tempfile.mkdtemp(prefix="forkpy")  # a Unix socket's path must be short
            atexit.register(shutil.rmtree, cls.folder, True)
            sock = os.path.join(cls.folder, "s")
            cls.proc = subprocess.Popen([sys.executable, "-m", "tests.forkserver", "--socket", sock], cwd=ROOT,
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                        env={**os.environ, "MUJOCO_GL": "disable"})
            assert cls.proc.stdout.readline() == "ready\n"
            exe = Path(cls.folder, "python")
            exe.write_text(f"#!{sys.executable} -S\nimport sys\nsys.path.insert(0, {str(ROOT)!r})\n"
                           f"from tests.forkserver import client\nclient({sock!r})\n")
            exe.chmod(0o755)
        return str(Path(cls.folder, "python"))


def python() -> str:
    """An executable that runs as `python` does (argv, working directory, environment, stdio, exit
    status, signals passed on) but forks from a server that has done the imports: for a script a
    test runs that starts stepwise's programs itself (PY=... results/continue_studies.sh)."""
    return Python.executable()


def run(argv, cwd=ROOT, env=None, timeout=600, capture_output=True, text=True) -> subprocess.CompletedProcess:
    """`python <argv...>` in cwd with env (default: this environment): as subprocess.run with
    capture_output and text (always: the keywords are there so a call reads like one), forked
    from the server when MUJOCO_GL is disable."""
    assert capture_output and text
    env = dict(os.environ if env is None else env)
    if env.get("MUJOCO_GL", "disable") != "disable":
        return subprocess.run([sys.executable, *argv], cwd=cwd, env=env, capture_output=True, text=True,
                              timeout=timeout)
    return Server.run(argv, cwd, env, timeout)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--socket"]:
        serve_socket(sys.argv[2])
    else:
        serve_started() if sys.argv[1:] == ["--started"] else serve()
