"""Numba kernels of sklearn-mocap.

The modules here hold the compiled inner loops; the public, validated entry
points live in the package proper (for example :mod:`sklearn_mocap.features`
wraps :mod:`sklearn_mocap._kernels.geometry`). Kernels trust their inputs:
float64/int64 C-contiguous arrays with valid indices, checked by the caller.
Nothing is imported here so that importing one kernel module does not pull
in (or compile) the others.
"""
