"""pytest settings of the FMU tests: the marker of the tests that also run with a line."""


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "line: also runs with the line variant (VV_TEST_LINE, tests/python/variant.py); "
        "tests/run.sh selects these with -m line",
    )
