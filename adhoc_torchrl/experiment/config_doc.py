"""The docs' configuration page, written from the settings classes:

    python -m adhoc_torchrl.experiment.config_doc > docs/configuration.md
"""
from __future__ import annotations

from adhoc_torchrl.experiment.config import compose_config, group_options, schema
from adhoc_torchrl.settings import declared, default_of

INTRO = """Every setting of a run, with its default, the values it takes and what it does, written from the
settings dataclasses (`python -m adhoc_torchrl.experiment.config_doc > docs/configuration.md`). Set one
on the command line as `key=value` (`python train.py planner.playouts=200 world.max_steps=100`); a
value of the wrong type, one out of range or an unknown key is refused in one line before anything
runs. `python train.py --cfg job` prints a run's whole config."""

GROUPS = {"agent": "who plays the ad hoc slot", "team": "its teammates' rule",
          "world": "the world's size: a config of conf/world/, or world.size=N",
          "planner": "the planner's settings as a set: thesis (§5.3) or lean (a tenth of its simulated steps)"}
RESUME = "| `resume` | | a run directory | its own overrides (its `.hydra/overrides.yaml`), then the ones given with it, in it |"


def shown(value) -> str:
    """A default as the command line writes it."""
    if isinstance(value, bool):
        return str(value).lower()
    return "[" + ", ".join(map(shown, value)) + "]" if isinstance(value, list) else str(value)


def cell(text: str) -> str:
    """Text inside a table cell: no HTML tag, no column break."""
    return text.replace("<", "&lt;").replace("|", "\\|")


def page() -> str:
    """The whole page, Markdown."""
    chosen = compose_config(hydra=True).hydra.runtime.choices
    lines = ["# Configuration", "", INTRO]
    for section, prefix, cls in schema():
        lines += ["", f"## {section}", "", f"`{cls.__name__}` in `{cls.__module__.replace('.', '/')}.py`.", "",
                  "| key | default | allowed | meaning |", "| --- | --- | --- | --- |"]
        if section == "run":
            lines += [f"| `{group}` | `{chosen[group]}` | {', '.join(group_options(group))} | "
                      f"{cell(meaning)} |" for group, meaning in GROUPS.items()]
        for f in declared(cls):
            lines.append(f"| `{prefix}{f.name}` | `{shown(default_of(f))}` | {cell(f.metadata['allowed'])} | {cell(f.metadata['doc'])} |")
        lines += [RESUME] if section == "run" else []
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(page(), end="")
