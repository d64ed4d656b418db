"""MJCF models shipped with asvsim (installed as the package data ``asvsim.models``)."""
