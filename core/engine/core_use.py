"""Which of the engine's own threads are busy: a solve that could split over two threads runs on
one while frames are overlapped (core.engine.frame_blocks), whose other thread has the second core.
"""
import contextlib
import threading

__all__ = ["second_core_busy", "using_second_core"]

_lock = threading.Lock()
_users = 0


def second_core_busy():
    """Is the engine running a second thread of its own right now (overlapped frames)?"""
    return _users > 0


@contextlib.contextmanager
def using_second_core():
    """While frames are overlapped: solves stay on one thread."""
    global _users
    with _lock:
        _users += 1
    try:
        yield
    finally:
        with _lock:
            _users -= 1
