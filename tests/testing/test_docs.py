"""docs/testing.md stays true: its Python examples run (against a small custom plant), and it
names every item and option of the plugin."""

import re
from pathlib import Path

import pytest

from verifiedrmpc.testing import plugin

from .plants import SCALAR
from .test_plugin import PROPERTIES

DOC = Path(__file__).resolve().parents[2] / "docs" / "testing.md"


def _python_blocks():
    return re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)


@pytest.mark.parametrize("index", range(len(_python_blocks())))
def test_python_examples_run(tmp_path, monkeypatch, index):
    (tmp_path / "my_plant.toml").write_text(SCALAR, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": f"docs_testing_{index}"}
    exec(compile(_python_blocks()[index], f"{DOC}:block{index + 1}", "exec"), namespace)
    tests = [fn for name, fn in namespace.items() if name.startswith("test_") and callable(fn)]
    assert tests, "the example defines no test"
    for fn in tests:
        fn()


def test_the_doc_names_every_item_and_option():
    text = DOC.read_text(encoding="utf-8")
    for name in PROPERTIES + ("--vr-plant", "--vr-backend", "--vr-examples", plugin.MARKER, plugin.SUITE_NODE_ID):
        assert name in text, name
    assert "DESIGN" not in text and "../shared" not in text
