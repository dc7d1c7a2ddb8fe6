"""The headless OpenGL context: moderngl on EGL (Mesa's llvmpipe on a CPU machine).

One context per thread, created on first use and kept: programs, buffers and
framebuffers of every renderer live in it, and a warm ``render()`` creates nothing. An EGL
context is current in the thread that made it, so a thread of its own (the lab's render thread)
gets a context of its own rather than one current elsewhere (which hangs or fails).
"""

from __future__ import annotations

import threading

from lightcheck.scenes.runtime import RuntimeSetupError

#: OpenGL 3.3 core is what the shaders need (GLSL 3.30, geometry shaders, float32 targets).
MIN_GL = 330
DRIVER_FIX = (
    "install the EGL/Mesa driver (Debian: `apt-get install -y libegl1 libegl-mesa0 "
    "libgl1-mesa-dri libgles2`; scripts/bootstrap.sh does this as root)"
)

_contexts = threading.local()


class GlslSetupError(RuntimeSetupError):
    """No usable OpenGL context on this machine; the message says how to fix it."""


def context():
    """This thread's moderngl context (EGL, standalone), created once per thread."""
    ctx = getattr(_contexts, "ctx", None)
    if ctx is None:
        ctx = _contexts.ctx = _create()
    return ctx


def _create():
    try:
        import moderngl
    except ImportError as exc:  # a broken install: moderngl is a dependency
        raise GlslSetupError(f"moderngl cannot be imported ({exc}); reinstall lightcheck") from None
    try:
        ctx = moderngl.create_standalone_context(backend="egl", require=MIN_GL)
    except Exception as exc:  # moderngl raises plain Exception/Error for a missing libEGL
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise GlslSetupError(
            f"no OpenGL {MIN_GL // 100}.{MIN_GL % 100 // 10} context over EGL ({reason}): {DRIVER_FIX}"
        ) from None
    return ctx


def check_context() -> dict:
    """Create the context if needed; return what it runs on, or raise :class:`GlslSetupError`."""
    ctx = context()
    return {
        "renderer": ctx.info.get("GL_RENDERER", "?"),
        "version": ctx.info.get("GL_VERSION", "?"),
        "vendor": ctx.info.get("GL_VENDOR", "?"),
    }
