"""The analysis report of the study, bpy-free (numpy + matplotlib; not part of the extension zip).

``study`` computes the graph data (channel graphs, error curves, per-joint
errors) from the interpolators' results; ``document`` runs the evaluation
loop, draws the graphs (PNG + SVG) and writes ``report.md`` and
``report.csv``.  ``python cli.py report`` is its command line.
"""
