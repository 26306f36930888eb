"""Numpy references of the per-tick kernels: the oracles the library's compiled code is tested against."""
