"""A computation in a forked child (dem_static/scene/background.py): its result, its
exception, its cancellation."""

import os
import time

import numpy as np
import pytest

from dem_static.errors import SceneError
from dem_static.scene import background

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")


def _work(x, fail=False):
    if fail:
        raise SceneError("sections: 'mid' crosses no link")
    return dict(total=float(np.sum(x)), pid=os.getpid())


def test_result_comes_from_another_process():
    x = np.arange(1000.0)
    job = background.Forked(_work, x)
    out = job.result()
    assert out["total"] == float(x.sum()) and out["pid"] != os.getpid()
    assert job.cpu >= 0 and job.wall > 0 and job.pid is None


def test_exception_of_the_child_is_raised_in_the_parent():
    job = background.Forked(_work, np.ones(3), True)
    with pytest.raises(SceneError, match="crosses no link"):
        job.result()


def test_cancel_kills_the_child():
    job = background.Forked(time.sleep, 60)
    pid = job.pid
    job.cancel()
    assert job.pid is None
    with pytest.raises(ChildProcessError):      # reaped: no such child any more
        os.waitpid(pid, os.WNOHANG)
    job.cancel()                                # twice: nothing left to do


def test_a_killed_child_is_a_resource_error():
    """A child that dies without a result (SIGKILL, as from the out-of-memory killer): one
    clear ResourceError naming the signal."""
    import signal
    from dem_static.errors import ResourceError

    job = background.Forked(time.sleep, 60)
    os.kill(job.pid, signal.SIGKILL)
    with pytest.raises(ResourceError, match="killed by signal 9"):
        job.result()
