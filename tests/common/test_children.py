"""Children: exit codes come back, and a stopped command leaves no child running."""
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from common.children import Children

SLEEP = [sys.executable, "-c", "import time; time.sleep(60)"]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_run_returns_the_exit_code():
    assert Children().run([sys.executable, "-c", "raise SystemExit(3)"]) == 3


def test_an_exception_in_the_block_stops_running_children_and_refuses_new_ones():
    children, codes = Children(grace=5), []
    worker = threading.Thread(target=lambda: codes.append(children.run(SLEEP)))
    with pytest.raises(KeyboardInterrupt):
        with children.stopped_on_exit():
            worker.start()
            while not children._running:
                time.sleep(0.01)
            raise KeyboardInterrupt
    worker.join(10)
    assert codes == [-signal.SIGTERM]
    with pytest.raises(RuntimeError, match="stopping"):
        children.run(SLEEP)


def test_sigterm_to_the_command_stops_its_children(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(
        "import sys, threading, time\n"
        "from common.children import Children\n"
        "children = Children(grace=5)\n"
        "with children.stopped_on_exit():\n"
        f"    threading.Thread(target=children.run, args=({SLEEP!r},), daemon=True).start()\n"
        "    while not children._running:\n"
        "        time.sleep(0.01)\n"
        "    print(next(iter(children._running)).pid, flush=True)\n"
        "    time.sleep(60)\n")
    env = dict(os.environ, PYTHONPATH=os.getcwd())
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, env=env)
    child = int(parent.stdout.readline())
    assert _alive(child)
    parent.send_signal(signal.SIGTERM)
    assert parent.wait(15) == 128 + signal.SIGTERM
    assert not _alive(child)
