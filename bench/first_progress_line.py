#!/usr/bin/python3
"""Seconds from starting a command to its first `train: step` progress line, on a terminal (a
pty) and in a log (a pipe): issue 39's "progress within 5 s".

    bench/first_progress_line.py build/trainer/train --data data/quickstart-PointGoal-phi0.6 --out /tmp/run --force

Each mode runs the command for at most 12 s, then interrupts it (the run keeps its checkpoint).
"""
import os
import pty
import select
import signal
import subprocess
import sys
import time


def first_line(command, terminal):
    if terminal:
        master, slave = pty.openpty()
        child = subprocess.Popen(command, stdin=slave, stdout=slave, stderr=slave)
        os.close(slave)
        fd = master
    else:
        child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        fd = child.stdout.fileno()
    start, seen, first = time.monotonic(), b"", None
    while first is None and time.monotonic() - start < 12:
        if select.select([fd], [], [], 0.05)[0]:
            try:
                chunk = os.read(fd, 65536)
            except OSError:  # the pty closes when the child ends
                break
            if not chunk:
                break
            seen += chunk
            if b"train: step " in seen:
                first = time.monotonic() - start
    child.send_signal(signal.SIGINT)
    child.wait()
    return first


if __name__ == "__main__":
    for terminal in (True, False):
        seconds = first_line(sys.argv[1:], terminal)
        where = "terminal" if terminal else "log"
        print(f"{where}: first progress line after " + (f"{seconds:.2f} s" if seconds is not None else "none within 12 s"))
