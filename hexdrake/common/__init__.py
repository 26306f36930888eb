"""Shared edges of every layer: validation and its caps (limits), typed YAML loading (config), atomic writes and
checked `.npz` files (files), a directory's write lock (locks), the pinned BLAS kernel and one BLAS thread (blas),
every terrain-seed range and noise-seed rule (seeds). Imports nothing else of hexdrake."""
