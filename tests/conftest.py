"""The tests run numpy on the kernels every entry point holds it to (config/numerics.py), so they see the courses sessions take."""

from config.numerics import hold_numpy_to_avx2

hold_numpy_to_avx2()
