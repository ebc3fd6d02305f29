"""``cli.py study``: the interpolation study over a whole database of clips, bpy-free, resumable.

``clips`` finds the clips and pairs each with its skeleton, ``task`` studies
one clip (the task a worker runs), ``engines`` runs the tasks (a process pool
or Dask), ``results`` keeps each clip's rows (resumable), ``runner`` is the
study loop and ``document`` writes ``study.md`` with its graphs.  Not part of
the extension zip.
"""
