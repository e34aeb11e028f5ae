"""Last words before Xlib ends the process: a fatal X IO error handler that saves first.

When the X server goes away or the window is killed (``xkill``, a window manager's "force quit"), Xlib
calls its IO error handler, whose default prints a line and calls ``exit`` - before Python runs again,
so no ``except`` or ``finally`` of the drive loop sees it. :func:`x_connection_guard` installs, for its
``with`` block, a handler (``XSetIOErrorHandler`` of the libX11 that SDL loaded, through ctypes) that
calls ``save`` - the drive session commits the run in progress - prints one line and ends the process
with exit status 2 (Xlib allows an IO error handler no return). Outside X11 (Wayland, macOS, Windows,
a dummy SDL driver) or without libX11 it does nothing.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Callable, Iterator
from typing import Any

X_IO_ERROR_EXIT_STATUS = 2
"""Exit status after a lost X connection (the CLI's status for an error it reports)."""
_IO_ERROR_HANDLER = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p)
_SAVES: list[Callable[[], str]] = []
"""What each active :func:`x_connection_guard` saves, innermost last."""


def libx11() -> Any | None:
    """The libX11 that SDL uses when its video driver is x11, else None."""
    import pygame

    if not pygame.display.get_init() or pygame.display.get_driver() != "x11":
        return None
    try:
        return ctypes.CDLL("libX11.so.6")
    except OSError:
        return None


def on_x_io_error(display: int | None) -> int:
    """Xlib's fatal IO error (``display`` unused): run every active save, print one line to stderr, end
    the process with :data:`X_IO_ERROR_EXIT_STATUS` (Xlib allows its IO error handler no return)."""
    del display
    said = []
    for save in reversed(_SAVES):
        try:
            said.append(save())
        except BaseException as error:  # the process ends next: report, never raise into C
            said.append(f"saving failed ({error})")
    print(f"the X connection was lost; {'; '.join(said) or 'nothing to save'}", file=sys.stderr, flush=True)
    os._exit(X_IO_ERROR_EXIT_STATUS)
    return 0


_HANDLER = _IO_ERROR_HANDLER(on_x_io_error)
"""The C callback Xlib calls; module-level, so it lives as long as the process."""


@contextlib.contextmanager
def x_connection_guard(save: Callable[[], str], library: Any | None = None) -> Iterator[bool]:
    """Within the block, a fatal X IO error calls ``save`` (returning what it saved, for the message)
    before the process ends (:func:`on_x_io_error`). Yields whether the handler is installed; ``library``
    is for tests (default :func:`libx11`)."""
    library = libx11() if library is None else library
    if library is None:
        yield False
        return
    library.XSetIOErrorHandler.restype = ctypes.c_void_p
    library.XSetIOErrorHandler.argtypes = [_IO_ERROR_HANDLER]
    _SAVES.append(save)
    previous = library.XSetIOErrorHandler(_HANDLER)
    try:
        yield True
    finally:
        _SAVES.remove(save)
        library.XSetIOErrorHandler(ctypes.cast(previous, _IO_ERROR_HANDLER) if previous else None)
