"""The kernels' loops over modes, floors and state entries, unrolled or not by the building's
width. Unrolled, every index is a compile-time constant and the local matrices stay in
registers: the paper's four-storey kernel runs about 1.2 times faster than with run-time
loops. But unrolled code grows with the storeys and LLVM's time grows faster still (cold
compiles: eight storeys took 75 s, twelve 314 s), while at eight storeys run-time loops run
as fast. So a loop is written once as

    for kb in range(ti.static(passes(n, 2 * n))):
        for k in ti.static(indices(kb, n, 2 * n)):

(the bounds as range's, after the width n): for a narrow building the outer loop runs once
and k takes each constant in turn; for a wide one the outer loop runs over the bounds and k
is its index. Cheap loops (a dot product with the floor masses) and the inner loop of a
matrix product stay unrolled: in a wide building they are O(n) code, and each run-time
loop, even one that runs once, costs a narrow building compile time.
"""
NARROW = 5  # modes (the storeys; one more on a pendulum) of the widest unrolled building


def _bounds(*bounds) -> tuple:
    return (0, *bounds) if len(bounds) == 1 else bounds


def passes(width: int, *bounds) -> int:
    """How many times the outer loop runs."""
    start, stop = _bounds(*bounds)
    return 1 if width <= NARROW else stop - start


def indices(run, width: int, *bounds):
    """The indices the inner (static) loop binds on the outer loop's run."""
    start, stop = _bounds(*bounds)
    return range(start, stop) if width <= NARROW else [run + start]
