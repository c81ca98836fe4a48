"""Reports how many exact-oracle comparisons the scale sweeps made (tests/sets/test_scale_sweep.py)."""


def pytest_terminal_summary(terminalreporter):
    from tests.sets.test_scale_sweep import EXACT_CHECKS
    if EXACT_CHECKS["count"]:
        terminalreporter.write_line(f"set-layer scale sweeps: {EXACT_CHECKS['count']} exact rational checks")
