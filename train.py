"""Run one ad hoc teamwork experiment (or a sweep with -m); the same as ``adhoc-train``.

    python train.py agent=handcoded team=greedy world=5
    python train.py -m agent=handcoded,random team=greedy,aware world=5,10,20
"""
import signal
import sys

if __name__ == "__main__":
    if hasattr(signal, "pthread_sigmask"):  # Ctrl-C held (cli.hold_interrupt) before the imports: one cut short breaks a library
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    from adhoc_torchrl.cli import train

    sys.exit(train())
