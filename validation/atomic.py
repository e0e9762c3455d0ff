"""Atomic file writes for the validation suite: the engine's own (temp file + fsync + os.replace)."""

from taichi_isph.io import atomic_write_bytes, atomic_write_json, atomic_write_text

__all__ = ["atomic_write_bytes", "atomic_write_json", "atomic_write_text"]
