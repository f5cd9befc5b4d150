"""Run one ad hoc teamwork experiment (or a sweep with -m); the same as ``adhoc-train``.

    python train.py agent=handcoded team=greedy world=5
    python train.py -m agent=handcoded,random team=greedy,aware world=5,10,20
"""
from adhoc_torchrl.cli import train

if __name__ == "__main__":
    train()
