"""Validation cases of taichi-isph and the generic runner that executes them.

``protocol`` says what a case module defines; ``runner`` plans, executes and judges runs; ``cli`` is the
``taichi-isph validate`` command (also ``python -m validation``). Importing this package imports no
case and does not start Taichi.
"""
