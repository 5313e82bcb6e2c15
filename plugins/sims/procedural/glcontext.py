"""The rasteriser's OpenGL context: one per process, through EGL (Mesa's llvmpipe on a machine without a GPU).

The context is created on first use, again in a forked child; llvmpipe reads its thread count
(``LP_NUM_THREADS``) when the context is made, so `gl_context` sets it from ``render_threads`` unless
the environment already does: 1 thread is ``LP_NUM_THREADS=0``, llvmpipe rasterising in the calling
thread (with 1 it hands each frame to a thread of its own and waits). A context is current in one
thread only; `made_current` runs a GL method with it current and gives the thread back the context
it had (habitat-sim's, say).
"""

from __future__ import annotations

import functools
import os
import threading

_CTX: dict = {}  # pid -> moderngl.Context
_CTX_THREAD: dict = {}  # pid -> the thread the context is current in
_FAILED: list[str] = []  # why no context could be made (tried once per process)


class GLUnavailable(RuntimeError):
    """No OpenGL 3.3 context through EGL here (no moderngl, no libEGL, no driver)."""


def gl_context(threads: int = 1):
    """This process's moderngl context (EGL, standalone); raises `GLUnavailable` with the reason."""
    pid = os.getpid()
    if pid in _CTX:
        return _CTX[pid]
    if _FAILED:
        raise GLUnavailable(_FAILED[0])
    if threads > 0:  # one thread: llvmpipe rasterises in the calling thread (0 extra threads), no hand-off to wait for
        os.environ.setdefault("LP_NUM_THREADS", str(int(threads) if threads > 1 else 0))
    try:
        import moderngl

        before = _egl_current()
        ctx = moderngl.create_standalone_context(require=330, backend="egl")
        _egl_restore(before)  # made current by its creation: give the thread back the context it had (habitat-sim's)
    except Exception as exc:  # ImportError, no libEGL, no display device: all mean "use the ray caster"
        _FAILED.append(f"{type(exc).__name__}: {str(exc).strip().splitlines()[0] if str(exc).strip() else 'no context'}")
        raise GLUnavailable(_FAILED[0]) from None
    _CTX.clear()  # a context inherited through fork is not usable here
    _CTX[pid] = ctx
    _CTX_THREAD.clear()
    _CTX_THREAD[pid] = threading.get_ident()
    return ctx


def _egl_current():
    """(libEGL, display, draw surface, read surface, context) current in this thread, or None where libEGL
    cannot be read; the context is 0 when none is current."""
    import ctypes

    try:
        egl = ctypes.CDLL("libEGL.so.1")
    except OSError:
        return None
    for name in ("eglGetCurrentDisplay", "eglGetCurrentContext"):
        getattr(egl, name).restype = ctypes.c_void_p
    egl.eglGetCurrentSurface.restype, egl.eglGetCurrentSurface.argtypes = ctypes.c_void_p, [ctypes.c_int]
    egl.eglMakeCurrent.restype, egl.eglMakeCurrent.argtypes = ctypes.c_uint, [ctypes.c_void_p] * 4
    return (egl, egl.eglGetCurrentDisplay(), egl.eglGetCurrentSurface(0x3059), egl.eglGetCurrentSurface(0x305A),  # EGL_DRAW, EGL_READ
            egl.eglGetCurrentContext())


def _egl_restore(before) -> None:
    """Make current again the context `_egl_current` read, if there was one: another library in the process
    keeps drawing into the context it believes current."""
    if before is not None and before[4]:
        egl, display, draw, read, context = before
        egl.eglMakeCurrent(display, draw, read, context)


def gl_thread() -> bool:
    """Whether the calling thread is the one this process's context is current in (a context is current in
    one thread only: another thread's frames come from the ray caster)."""
    return _CTX_THREAD.get(os.getpid()) == threading.get_ident()


def made_current(method):
    """Run a GL method with this process's context made current, and the one current before restored after:
    another library in the process (habitat-sim's renderer, say) may have made its own EGL context current in this
    thread, and GL calls would then go to that one ("cannot create buffer")."""
    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        if not gl_thread():  # the method itself falls back to the ray caster off the context's thread
            return method(self, *args, **kwargs)
        with self.ctx:
            return method(self, *args, **kwargs)
    return wrapper


def gl_available() -> tuple[bool, str]:
    """(whether the rasteriser can run here, why not)."""
    try:
        gl_context()
        return True, ""
    except GLUnavailable as exc:
        return False, str(exc)
