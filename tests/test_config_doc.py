"""docs/configuration.md is the page the settings classes write."""
from pathlib import Path

from adhoc_torchrl.experiment.config import setting_fields
from adhoc_torchrl.experiment.config_doc import page

PAGE = Path(__file__).resolve().parents[1] / "docs" / "configuration.md"


def test_the_configuration_page_is_the_one_the_code_writes():
    assert PAGE.read_text() == page(), "run: python -m adhoc_torchrl.experiment.config_doc > docs/configuration.md"


def test_the_page_lists_every_setting_with_its_meaning():
    text = page()
    assert text.startswith("# Configuration\n")
    for key, setting in setting_fields().items():
        assert f"| `{key}` |" in text, key
        assert setting.metadata["doc"], f"{key} has no doc= text"
