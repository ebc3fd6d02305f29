"""Threads and processes, bpy-free: how many workers to use and a thread map (:mod:`.workers`), one
BLAS thread inside a block of threaded numpy work (:mod:`.blas_threads`), the heap of a numpy process
(:mod:`.heap`), child processes that end with their parent (:mod:`.children`)."""
