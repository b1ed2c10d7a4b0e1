"""A software prefetch for the numba kernels: ``prefetch(a, k)`` asks the CPU to bring the cache
line of element ``k`` of the contiguous array ``a`` (counted flat, as ``a.reshape(-1)[k]``) into
its L2 cache, and returns at once.

Why the contact kernels need it. A row of the half neighbour list reads its partners j > i,
and in a packing built layer by layer they lie about a layer ahead (measured:
benchmarks/README.md, "Prefetch"): farther than the hardware prefetchers run ahead of the
row stream, so once the state no longer fits the caches the first row to reach a particle
waits for memory. Prefetching, a few rows ahead, the state of a row's furthest partner (the
rows are sorted, so it is the row's last entry, and usually the first row to reach that
particle) hides that wait (benchmarks/README.md, "Prefetch"); where the state fits the
caches the prefetches only cost instructions, so the kernels leave them out below
:data:`MIN_PARTICLES`.

A prefetch is a hint: it never faults, changes no value, and an address outside the array
only wastes the hint. The kernels that use it are in :mod:`granular.engine.contact`.
"""

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

MIN_PARTICLES = 16384
"""The contact kernels prefetch for this many particles and more: below it the state stays
in the caches (measured: benchmarks/README.md, "Prefetch"), where prefetches only cost
instructions; between the counts where prefetching gained nothing and where it did
(benchmarks/README.md, "Prefetch"); no result depends on it."""

ROWS_AHEAD = 8
"""How many rows ahead the contact kernels prefetch a row's furthest partner: about a memory
latency's worth of rows (a wide range of values does as well)."""


@intrinsic
def prefetch(typingctx, array, index):
    """``prefetch(a, k)``: a read prefetch of element ``k`` (flat) of ``a`` into L2 (LLVM's
    ``llvm.prefetch``, locality 2); no effect on any value."""
    if not isinstance(array, types.Array) or not isinstance(index, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        aryty, idxty = signature.args
        ary = context.make_array(aryty)(context, builder, args[0])
        k = context.cast(builder, args[1], idxty, types.intp)
        size = context.get_abi_sizeof(context.get_data_type(aryty.dtype))
        address = builder.add(builder.ptrtoint(ary.data, cgutils.intp_t),
                              builder.mul(k, cgutils.intp_t(size)))
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
            "llvm.prefetch.p0i8")     # the typed-pointer name, which LLVM 15+ upgrades
        # read (0), locality 2 (L2: the line waits there for tens of rows), data cache (1)
        builder.call(fn, [builder.inttoptr(address, i8p), i32(0), i32(2), i32(1)])
        return context.get_dummy_value()

    return types.void(array, index), codegen
