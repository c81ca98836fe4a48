"""pytest plugin: ``pytest --vr-plant my_plant.toml`` runs verifiedrmpc's soundness property
suite (:mod:`verifiedrmpc.testing.suite`) on a plant, as ordinary pytest items.

Options (group "verifiedrmpc"):

* ``--vr-plant PLANT`` — a plant file or an embedded plant name; repeatable, or a comma list.
  Without it the plugin only adds its options and changes nothing else.
* ``--vr-backend fast|mpmath`` — the interval backend of every evaluator (default ``fast``).
* ``--vr-examples N`` — hypothesis examples per property (default 10).

The suite is added to the session's collection as one module with the node id
``verifiedrmpc-soundness``; its items carry the marker ``vr_soundness`` (``-m vr_soundness``
runs the suite alone) and are parametrized by plant (``-k example2d``).  A summary section at the
end says, per item, how many checks were made and why an item was skipped.

Loading: installed, the ``pytest11`` entry point ``verifiedrmpc`` loads this module at every
pytest start-up, so it imports nothing heavy until a plant is asked for.  From a source tree,
``-p verifiedrmpc.testing.plugin`` loads it; if the entry point is installed as well, the
module registered through ``-p`` blocks the entry point (the same module registered twice would
make pytest refuse to start).
"""

import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

__all__ = ["ENTRY_POINT", "SUITE_NODE_ID", "MARKER", "TALLY_PROPERTY", "PLANTS_KEY", "PlantEntry"]

#: Name of the ``pytest11`` entry point that loads this module.
ENTRY_POINT = "verifiedrmpc"
#: Node id of the suite's module in the collection.
SUITE_NODE_ID = "verifiedrmpc-soundness"
MARKER = "vr_soundness"
#: Name of the ``user_properties`` entry in which an item records what it checked.
TALLY_PROPERTY = "verifiedrmpc"
_BACKENDS = ("fast", "mpmath")
_DEFAULT_EXAMPLES = 10          # kept equal to tolerances.DEFAULT_EXAMPLES (not imported: start-up cost)


@dataclass(frozen=True)
class PlantEntry:
    """A plant asked for with ``--vr-plant``: the text given, the item id, the loaded Plant."""

    source: str
    id: str
    plant: object


PLANTS_KEY = pytest.StashKey[list]()
_ORDER_KEY = pytest.StashKey[dict]()


def pytest_addoption(parser):
    group = parser.getgroup("verifiedrmpc", "verifiedrmpc soundness property suite")
    group.addoption("--vr-plant", action="append", default=[], metavar="PLANT",
                    help="run the soundness property suite on this plant file (or embedded plant name); "
                         "repeatable, or a comma-separated list")
    group.addoption("--vr-backend", choices=_BACKENDS, default="fast",
                    help="interval backend of the suite's evaluators (default: fast)")
    group.addoption("--vr-examples", type=int, default=_DEFAULT_EXAMPLES, metavar="N",
                    help=f"hypothesis examples per property of the suite (default: {_DEFAULT_EXAMPLES})")


def pytest_plugin_registered(plugin, plugin_name, manager):
    """Registered under another name (``-p verifiedrmpc.testing.plugin``): block the entry point,
    which would register this same module a second time."""
    if plugin is sys.modules.get(__name__) and plugin_name != ENTRY_POINT:
        manager.set_blocked(ENTRY_POINT)


def _sources(values):
    """The plant texts of the (repeatable, comma-separated) option, in order, without repeats."""
    out = []
    for value in values:
        for part in value.split(","):
            part = part.strip()
            if part and part not in out:
                out.append(part)
    return out


def _ids(sources):
    """Item ids: the file stem (or embedded name), the full text where stems repeat."""
    stems = [Path(s).stem if s.endswith(".toml") else s for s in sources]
    return [stem if stems.count(stem) == 1 else src for stem, src in zip(stems, sources)]


def pytest_configure(config):
    config.addinivalue_line("markers", f"{MARKER}: an item of verifiedrmpc's soundness property suite (--vr-plant)")
    sources = _sources(config.getoption("vr_plant") or [])
    if not sources:
        return
    if config.getoption("vr_examples") < 1:
        raise pytest.UsageError(f"--vr-examples: expected at least 1, got {config.getoption('vr_examples')}")
    from ..errors import PlantError
    from ..plant import load_plant
    plants = []
    for source in sources:
        try:
            plants.append(load_plant(source))
        except PlantError as exc:
            raise pytest.UsageError(f"--vr-plant: {exc}") from None
    config.stash[PLANTS_KEY] = [PlantEntry(s, i, p) for s, i, p in zip(sources, _ids(sources), plants)]
    _warn_if_rootdir_took_the_plant(config)


def _warn_if_rootdir_took_the_plant(config):
    """pytest picks its rootdir before plugin options are known, so ``--vr-plant PATH`` (a
    separate argument) counts as a test path there; without a configuration file, a plant file
    outside the invocation directory may then move the rootdir (and hide conftest fixtures)."""
    if config.inipath is not None:
        return
    args = list(config.invocation_params.args)
    here = Path(config.invocation_params.dir).resolve()
    for flag, value in zip(args, args[1:]):
        if flag != "--vr-plant":
            continue
        path = Path(here, value).resolve()
        if path.exists() and here not in path.parents:
            config.issue_config_time_warning(pytest.PytestConfigWarning(
                f"--vr-plant {value}: pytest took this file for a test path when it chose the rootdir "
                f"({config.rootpath}); write --vr-plant={value} to keep the rootdir of {here}"), stacklevel=2)


class SuiteModule(pytest.Module):
    """The suite module, imported by name (not from a path: it lives in the installed package,
    outside the rootdir, and must be the module the package already holds)."""

    def _getobj(self):
        # pytest's hook for a collector's object (``Module.obj``); the default imports from a path
        import importlib
        return importlib.import_module("verifiedrmpc.testing.suite")


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """Append the suite to what the session collects, when plants were asked for."""
    outcome = yield
    if not isinstance(collector, pytest.Session) or not collector.config.stash.get(PLANTS_KEY, None):
        return
    report = outcome.get_result()
    if report.passed:
        path = Path(__file__).with_name("suite.py")
        report.result.append(SuiteModule.from_parent(collector, path=path, nodeid=SUITE_NODE_ID))


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(session, config, items):
    """Remember the order of the items, for the summary."""
    if config.stash.get(PLANTS_KEY, None):
        config.stash[_ORDER_KEY] = {item.nodeid: k for k, item in enumerate(items)}


def _tallies(terminalreporter):
    for reports in terminalreporter.stats.values():
        for rep in reports:
            if getattr(rep, "when", None) != "call":
                continue
            for name, value in getattr(rep, "user_properties", ()):
                if name == TALLY_PROPERTY:
                    yield rep, value


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """Per item of the suite: what it checked, or why it was skipped."""
    if not config.stash.get(PLANTS_KEY, None):
        return
    order = config.stash.get(_ORDER_KEY, {})
    rows = sorted(_tallies(terminalreporter), key=lambda r: (order.get(r[0].nodeid, len(order)), r[0].nodeid))
    if not rows:
        return
    terminalreporter.section("verifiedrmpc soundness suite")
    for rep, tally in rows:
        counts = ", ".join(f"{v} {k}" for k, v in tally["counts"].items()) or "no checks"
        terminalreporter.write_line(f"{rep.outcome.upper():8} [{tally['id']}] {tally['plant']}: {tally['property']}: "
                                    f"{counts}")
        if rep.skipped and isinstance(rep.longrepr, tuple):
            terminalreporter.write_line(f"         skipped: {rep.longrepr[2].removeprefix('Skipped: ')}")
        for note in tally["notes"]:
            terminalreporter.write_line(f"         note: {note}")
