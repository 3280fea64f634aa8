"""A training command whose process kills itself (SIGKILL, as `kill -9`) just before step K trains:

    python -m tests.perception.training.kill_at_step MODULE K ARGV...

MODULE is a training command module with a `COMMAND` (`perception.training.cli.TrainCommand`);
steps 1..K run and are logged, and the process dies with whatever the last checkpoint holds.
"""
import dataclasses
import importlib
import os
import signal
import sys


def main() -> None:
    module, kill_step, argv = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
    command = importlib.import_module(module).COMMAND

    def build(run):
        parts = command.build(run)
        before = parts.before_step

        def before_step(step: int, total: int) -> dict:
            if step == kill_step:
                os.kill(os.getpid(), signal.SIGKILL)
            return before(step, total) if before else {}
        parts.before_step = before_step
        return parts
    dataclasses.replace(command, build=build).main(argv)


if __name__ == "__main__":
    main()
