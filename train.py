"""Run one ad hoc teamwork experiment (or a sweep with -m); the same as ``adhoc-train``.

    python train.py agent=handcoded team=greedy world=5
    python train.py -m agent=handcoded,random team=greedy,aware world=5,10,20
"""
import sys

if __name__ == "__main__":
    from adhoc_torchrl.experiment.signals import hold_interrupt

    hold_interrupt()  # before the command line's imports: an import interrupted half-way leaves a library broken
    from adhoc_torchrl.cli import train

    sys.exit(train())
