"""numpy's huge-page advice is off during a scene run and restored after it (scene/pages.py)."""

import pytest

from dem_static.scene import pages
from dem_static.scene import run as run_module
from test_scene import PLATE

pytestmark = pytest.mark.skipif(pages._switch is None, reason="numpy has no huge-page switch")


def state():
    """numpy's current setting, read by setting it back to itself."""
    value = pages._switch(True)
    pages._switch(value)
    return value


@pytest.mark.parametrize("before", [True, False])
def test_small_pages_turns_the_advice_off_and_restores_it(before):
    pages._switch(before)
    try:
        with pages.small_pages():
            assert state() is False
        assert state() is before
        with pytest.raises(RuntimeError):
            with pages.small_pages():
                raise RuntimeError("inside")
        assert state() is before
    finally:
        pages._switch(True)


def test_run_scene_runs_with_small_pages(monkeypatch):
    seen = []
    original = run_module.validate_scene

    def spy(*args, **kwargs):
        seen.append(state())
        return original(*args, **kwargs)

    monkeypatch.setattr(run_module, "validate_scene", spy)
    pages._switch(True)
    result = run_module.run_scene(PLATE, write=False)
    assert result.summary["particles"] > 0
    assert seen == [False]
    assert state() is True
