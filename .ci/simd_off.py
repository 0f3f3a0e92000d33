"""Print the ``NPY_DISABLE_CPU_FEATURES`` value that turns off numpy's highest SIMD level here.

numpy picks the kernels of its ufuncs (exp, sin, tan, power, ...) at run time by the SIMD
level the CPU has beyond numpy's compiled baseline (what ``numpy.show_runtime()`` lists as
"found"). Two implementations of one computation (numpy against numba) can differ in the last
bit on one level and not on another, so CI runs the ``cross_impl`` tests once as the machine
is and once with the highest found level turned off (``.ci/run``).

The highest level is every found feature from the last level on: on x86-64 ``X86_V4`` and
the AVX-512 groups built on it (``AVX512_ICL``, ``AVX512_SPR``) go together, since turning
off ``X86_V4`` alone leaves them on; elsewhere the last found feature. Prints nothing when
numpy finds nothing beyond its baseline (there is no second path to test).
"""

from __future__ import annotations

from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__


def highest_level(dispatch: list[str], found: dict[str, bool]) -> list[str]:
    """The found dispatch features that make up the highest level, low to high."""
    have = [name for name in dispatch if found.get(name)]
    if not have:
        return []
    x86_v4 = [n for n in have if n == "X86_V4" or n.startswith("AVX512")]
    return x86_v4 if x86_v4 else have[-1:]


if __name__ == "__main__":
    print(" ".join(highest_level(list(__cpu_dispatch__), dict(__cpu_features__))))
