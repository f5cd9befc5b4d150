"""Run one ad hoc teamwork experiment (or a sweep with -m); the same as ``adhoc-train``.

    python train.py agent=handcoded team=greedy world=5
    python train.py -m agent=handcoded,random team=greedy,aware world=5,10,20
"""
import sys

if __name__ == "__main__":
    try:
        from adhoc_torchrl.experiment.signals import hold_interrupt

        hold_interrupt()  # Ctrl-C while the command line loads stops it once loaded
        from adhoc_torchrl.cli import train
    except KeyboardInterrupt:  # Ctrl-C before it was held
        print("interrupted before the run started: nothing was written", file=sys.stderr)
        sys.exit(130)
    train()
