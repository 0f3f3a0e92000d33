import matplotlib

matplotlib.use("Agg")


def pytest_collection_modifyitems(config, items):
    """Tests marked ``stress`` (long fault repetitions) run only when asked: ``-m stress``."""
    import pytest

    if "stress" in (config.getoption("markexpr") or ""):
        return
    skip = pytest.mark.skip(reason="a stress test: run it with pytest -m stress")
    for item in items:
        if "stress" in item.keywords:
            item.add_marker(skip)
