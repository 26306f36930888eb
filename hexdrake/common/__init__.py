"""Shared edges of every layer: validation and its caps (limits), typed YAML loading (config), atomic writes and
checked `.npz` files (files). Imports nothing else of hexdrake."""
