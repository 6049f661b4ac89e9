"""Shared test helpers: spin executors until a condition holds (no sleeps); tile plain sets."""
import time


def spin_until(executor, condition, timeout=20.0):
    """Spin ``executor`` until ``condition()`` is true; fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"condition not met within {timeout} s")
        executor.spin_once(timeout_sec=0.05)


def tiled(tiling, sets, **kw):
    """TiledSets of polygonal sets, one per l (each cut along the tiles it meets)."""
    from uav_search_agent.model.polygons import members
    from uav_search_agent.model.tiles import TiledSets
    return TiledSets.from_members(tiling, [members(g) for g in sets], **kw)
