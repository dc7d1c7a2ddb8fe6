"""Runs (floor 2, above ``figures`` and ``store``): what renders and compares a scene: the
renderer registry (``renderers``), the Mitsuba session (``session``), a scene's options
(``scene_options``), the local renders (``local_renders``), ``compare``, ``regression`` (the
plugin's checks), the ladders (``ablate``), the accuracy sweep (``accuracy``, ``sweeps``) and
the fits (``fit``, ``brdf_fit``)."""
