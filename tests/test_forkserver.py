"""tests/forkserver.py's python(): an executable that behaves as `python` to a script that runs it."""
import os
import signal
import subprocess
import time

import pytest

from tests import forkserver


def test_python_gives_the_programs_stdio_exit_status_and_environment_and_passes_a_signal_on(tmp_path):
    exe = forkserver.python()
    code = ("import os, sys, tempfile; print(os.getcwd(), os.environ['PROBE'], tempfile.gettempdir()); "
            "print('err', file=sys.stderr); sys.exit(3)")
    # TMPDIR too, which the server (its own temp dir long chosen) must not answer for the program
    res = subprocess.run([exe, "-c", code], cwd=tmp_path, env={**os.environ, "PROBE": "here", "TMPDIR": str(tmp_path)},
                         capture_output=True, text=True, timeout=60)
    assert (res.returncode, res.stdout, res.stderr) == (3, f"{tmp_path} here {tmp_path}\n", "err\n")
    # SIGTERM to the executable reaches the program, which dies of it, and so does the executable
    code = "import os, time; open('pid', 'w').write(str(os.getpid())); time.sleep(60)"
    proc = subprocess.Popen([exe, "-c", code], cwd=tmp_path)
    deadline = time.time() + 30
    while not (tmp_path / "pid").exists() or not (tmp_path / "pid").read_text():
        assert time.time() < deadline, "the program did not start"
        time.sleep(0.02)
    child = int((tmp_path / "pid").read_text())
    assert child != proc.pid  # forked from the server, not the executable itself
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == -signal.SIGTERM
    with pytest.raises(ProcessLookupError):  # it ended (the server answers once it has reaped it)
        os.kill(child, 0)
