"""How every kernel the compiled closed loop reaches is compiled: ``@nb.njit(**LOOP_KERNEL)``.

The loop (:mod:`flatpilot.sim.closed_loop`) runs without numba's reference counting: with it,
each call of a kernel numba does not inline increments and decrements the count of each of its
array arguments, atomically (about 300 times a vehicle-step, 40 % of the loop's time). numba
keys a compiled kernel by its argument types, not by these options, in memory and in its disk
cache; so a kernel compiled with reference counting (first called, say, from a batch function)
would be linked into the loop as it is. Every kernel the loop reaches therefore carries the
options itself, whoever compiles it first (``tests/sim/test_compile.py`` walks the registered
kinds' kernels and what they call).

A loop kernel allocates nothing (no ``np.empty``, no array from a tuple): the loop hands it
every scratch row it needs.

Examples
--------
>>> sorted(LOOP_KERNEL.items())
[('_nrt', False), ('cache', True), ('error_model', 'numpy')]
"""

__all__ = ["LOOP_KERNEL"]

#: numba options of a loop kernel: cached on disk, the numpy error model (no division checks),
#: no reference counting.
LOOP_KERNEL = dict(cache=True, error_model="numpy", _nrt=False)
