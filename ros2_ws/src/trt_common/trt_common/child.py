"""Child processes that end with their parent, even one killed by SIGKILL (Linux).

``trt fly --processes`` starts every node as its own process. Were the parent killed (SIGKILL,
the OOM killer, a crash), its children would run on, orphaned, and the recorder's bag would
grow. :func:`command` wraps a child's command line in ``python -m trt_common.child PPID CMD
...``: that small launcher asks the kernel to send it ``signal`` (SIGTERM) when its parent
dies (``prctl(PR_SET_PDEATHSIG)``, kept across ``execve``), checks that the parent is still the
one that started it (it may have died already, before the request), and then ``exec``s the
command in its place, so the node runs with the parent's process as its parent and the request
in force. A TRT node ends on SIGTERM as on Ctrl-C (rclpy shuts down; the recorder closes its
bag). Started in a process group of its own (``process_group=0``), a child does not get the
terminal's Ctrl-C either: the parent stops its children itself, in order.

On other systems (no ``prctl``) the launcher only ``exec``s the command.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

PR_SET_PDEATHSIG = 1


def set_parent_death_signal(sig: int = signal.SIGTERM) -> bool:
    """Ask the kernel for ``sig`` when this process's parent ends; False where not supported."""
    if not sys.platform.startswith('linux'):
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), 'prctl(PR_SET_PDEATHSIG) failed')
    return True


def command(argv: list[str], parent_pid: int | None = None,
            sig: int = signal.SIGTERM) -> list[str]:
    """``argv`` wrapped so that the process ends (``sig``) when ``parent_pid`` (this one) does."""
    parent = os.getpid() if parent_pid is None else int(parent_pid)
    return [sys.executable, '-m', 'trt_common.child', str(parent), str(int(sig)), *argv]


def main(argv: list[str] | None = None) -> int:
    """``python -m trt_common.child PARENT_PID SIGNAL CMD [ARG ...]``: see the module docstring."""
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) < 3:
        print('usage: python -m trt_common.child PARENT_PID SIGNAL CMD [ARG ...]',
              file=sys.stderr)
        return 2
    parent, sig, cmd = int(args[0]), int(args[1]), args[2:]
    set_parent_death_signal(sig)
    if os.getppid() != parent:          # the parent died before the request took effect
        return 128 + sig
    try:
        os.execvp(cmd[0], cmd)
    except OSError as exc:
        print(f'trt_common.child: cannot run {cmd[0]}: {exc.strerror}', file=sys.stderr)
        return 127


if __name__ == '__main__':
    sys.exit(main())
