"""The trial link of a user's shaders, run by ``program.trial_link`` in a child process
(``scenes.budget.call``, ``standalone``: this file is loaded alone, so it imports nothing of
lightcheck and returns built-in types)."""

from __future__ import annotations


def link(vertex: str, fragment: str) -> str | None:
    """Compile and link the two sources on a fresh EGL context: the driver's error text, or
    None when they link."""
    import moderngl

    ctx = moderngl.create_standalone_context(backend="egl", require=330)
    try:
        ctx.program(vertex_shader=vertex, fragment_shader=fragment)
    except moderngl.Error as exc:
        return str(exc)
    finally:
        ctx.release()
    return None
