"""Summary line for the decorated-enclosure checks of the interval tests."""


def pytest_terminal_summary(terminalreporter):
    from .checks import COUNT, decorated_summary
    if COUNT["decorated"]:
        terminalreporter.write_line(decorated_summary())
