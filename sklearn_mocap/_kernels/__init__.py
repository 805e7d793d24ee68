"""Numba kernels of sklearn-mocap.

The modules here hold the compiled inner loops; the public, validated entry
points live in the package proper (for example :mod:`sklearn_mocap.features`
wraps :mod:`sklearn_mocap._kernels.geometry`). Kernels trust their inputs:
float64/int64 C-contiguous arrays with valid indices, checked by the caller.
Nothing is imported here so that importing one kernel module does not pull
in (or compile) the others.

The per-frame search loops (``_search_into``, ``_complete_into``,
``_pair_mask`` ...) are compiled with ``_nrt=False``: without Numba's runtime
they take arrays as borrowed and count no references. With it, every call of
a helper that takes arrays (``inline="always"`` ones included) costs atomic
increments and decrements of their reference counts, a large share of the
completion search's time (see the user guide's design decisions). Such
a function allocates nothing (no ``np.empty``, no ``argsort``); its buffers
come from the batch function that calls it, which keeps the runtime.
"""
