"""Shared test helpers: spin executors until a condition holds (no sleeps)."""
import time


def spin_until(executor, condition, timeout=20.0):
    """Spin ``executor`` until ``condition()`` is true; fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"condition not met within {timeout} s")
        executor.spin_once(timeout_sec=0.05)
