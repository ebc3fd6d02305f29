"""``cli.py report`` and ``cli.py evaluate``: one run's analysis, bpy-free (numpy + matplotlib, not zipped).

``evaluation`` is the error table (one row per clip, N and method; numpy
only, so a study worker can use it), ``reduction`` the key-reduction points
against uniform keys, ``graphs`` the data behind the report's graphs, and
``document`` draws them (PNG + SVG) and writes ``report.md`` and ``report.csv``.
"""
