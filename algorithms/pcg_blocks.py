"""The long uniform fill's block loop in AVX-512 IFMA, compiled by LLVM apart from numba.

``uniform._fill_lanes`` steps ``LANES`` interleaved PCG64 chains, s <- a^L s + c_L
(mod 2^128), and turns each new state into numpy's double. A 64 x 64 -> 128-bit product has
no vector instruction; numba's loop forms it from four 32-bit products a lane (about 38
vector operations for 8 doubles). On a CPU with AVX-512 IFMA (``vpmadd52luq`` /
``vpmadd52huq``: the low or high 52 bits of a 52 x 52-bit product, added to a lane) the
state is kept as three 52-bit limbs, s = s0 + s1 2^52 + s2 2^104, and the product mod 2^128
takes nine fused multiply-adds and a carry pass (about 27 operations for 8 doubles):

    r0 = c0 + lo(s0 a0)
    r1 = c1 + hi(s0 a0) + lo(s0 a1) + lo(s1 a0)
    r2 = c2 + hi(s0 a1) + hi(s1 a0) + lo(s0 a2) + lo(s1 a1) + lo(s2 a0)   (mod 2^24)

then r1 += r0 >> 52, r2 += r1 >> 52, and r0, r1 masked to 52 bits (r2's bits above 24
weigh 2^128 or more: they never reach a lower bit, and the shifts that read r2 drop them).
The arithmetic is exact, so the doubles are the same; 30,000 take 0.51-0.53 against 1.0 ns
each through ``uniform.uniform`` on the 2-core VM (Intel Xeon with AVX-512 IFMA).

numba cannot set the vector width or the target features of one function, so the loop is
written here in LLVM IR (``llvmlite.ir``), compiled by its own MCJIT engine with 512-bit
vectors, and registered as the symbol ``uavbench_pcg_blocks``; numba's code calls it by
that name (``types.ExternalFunction``), so numba's cache keeps working: the symbol is
resolved when a cached kernel is loaded, and this module registers it on import, before
any kernel that fills. ``kind()`` tells the compiled code at run time which loop to take
(``choice``): ``IFMA`` (1) for this one; ``PAIRS`` (2) for ``uniform._fill_pairs``, two
scalar chains in LLVM's native 128-bit products, on AMD Zen 2 (LLVM's ``znver2``): 30,000
doubles took 1.50-1.52 against 1.90-1.91 ns each through the vector lanes on the 2-core AMD
EPYC VM (Zen 1, ``znver1``, whose 256-bit vector operations split in two, is taken with
it, unmeasured); ``LANES_KIND`` (0) for numba's vector loop elsewhere. ``UAVBENCH_FILL``
in the environment overrides the CPU's choice: ``numba`` or ``lanes`` for numba's vector
loop, ``pairs`` for the two chains (any other value: one line on stderr, and the CPU's
choice). Every loop gives the same doubles and states; where IFMA is not taken the symbol
``blocks`` does nothing.
"""

from __future__ import annotations

import os
import sys

import llvmlite.binding as ll
from llvmlite import ir
from numba import types

LANES = 32            # chains of the long fill (uniform._fill_lanes): 4 vectors of 8 lanes
WIDTH = 8             # uint64 lanes in a 512-bit vector
NAME, KIND = "uavbench_pcg_blocks", "uavbench_pcg_kind"
LANES_KIND, IFMA, PAIRS = 0, 1, 2  # kind(): numba's vector lanes, this loop, two chains
PAIR_CPUS = ("znver1", "znver2")   # LLVM's names of the CPUs whose fill is the two chains
_M52 = (1 << 52) - 1

# blocks(out, count, hi, lo, a_hi, a_lo, c_hi, c_lo): addresses of out (float64) and of the
# LANES chains' state halves (uint64, updated in place), count blocks of LANES doubles
# (blocks 1 .. count - 1 written), the step's multiplier a^L and increment c_L halves
blocks = types.ExternalFunction(NAME, types.void(types.intp, types.int64, types.intp,
                                                  types.intp, types.uint64, types.uint64,
                                                  types.uint64, types.uint64))
kind = types.ExternalFunction(KIND, types.int64())


def supported(features: str | None = None) -> bool:
    """Whether the CPU (LLVM's host features, or ``features``) has AVX-512 F and IFMA and
    the environment leaves the fill to this loop (``UAVBENCH_FILL`` is not set to another)."""
    if os.environ.get("UAVBENCH_FILL", "") in ("numba", "lanes", "pairs"):
        return False
    if features is None:
        try:
            features = ll.get_host_cpu_features().flatten()
        except RuntimeError:  # LLVM cannot read this CPU's features: numba's loop
            return False
    return {"+avx512f", "+avx512ifma"} <= set(features.split(","))


def choice(features: str | None = None, cpu: str | None = None) -> int:
    """The fill this process takes (``kind()``): ``IFMA`` where ``supported``, else
    ``PAIRS`` on the CPUs named in ``PAIR_CPUS`` (LLVM's host name, or ``cpu``) or where
    ``UAVBENCH_FILL`` is ``pairs``, else ``LANES_KIND``."""
    asked = os.environ.get("UAVBENCH_FILL", "")
    if asked in ("numba", "lanes"):
        return LANES_KIND
    if asked == "pairs":
        return PAIRS
    if asked:  # every loop draws the same numbers: one line, and the CPU's choice
        sys.stderr.write(f"uavbench: UAVBENCH_FILL={asked!r} is not one of numba, lanes, "
                         "pairs; the CPU's choice fills\n")
    if supported(features):
        return IFMA
    return PAIRS if (ll.get_host_cpu_name() if cpu is None else cpu) in PAIR_CPUS \
        else LANES_KIND


def module_ir(kind_value: int) -> str:
    """The LLVM IR of ``blocks`` and ``kind``: the IFMA loop and a ``kind`` of 1 for
    ``IFMA``, else a ``blocks`` that returns at once and a ``kind`` of ``kind_value``."""
    i64 = ir.IntType(64)
    module = ir.Module("uavbench_pcg")
    module.triple = ll.get_process_triple()
    kind_fn = ir.Function(module, ir.FunctionType(i64, []), KIND)
    ir.IRBuilder(kind_fn.append_basic_block("entry")).ret(ir.Constant(i64, kind_value))
    fn = ir.Function(module, ir.FunctionType(ir.VoidType(), [i64] * 8), NAME)
    if kind_value != IFMA:
        ir.IRBuilder(fn.append_basic_block("entry")).ret_void()
        return str(module)
    _ifma_loop(module, fn)
    # the one function that may use 512-bit registers (LLVM's default prefers 256 bits)
    text = str(module)
    close = text.index(")", text.index(f'define void @"{NAME}"('))
    text = text[:close + 1] + " #0" + text[close + 1:]
    return text + ('\nattributes #0 = { nounwind "prefer-vector-width"="512" '
                   '"min-legal-vector-width"="512" }\n')


def _ifma_loop(module: ir.Module, fn: ir.Function) -> None:
    """The body of ``blocks``: load the chains as limbs, step and convert every block, store
    the last states back."""
    i64, f64, i32 = ir.IntType(64), ir.DoubleType(), ir.IntType(32)
    vec, dvec = ir.VectorType(i64, WIDTH), ir.VectorType(f64, WIDTH)
    fma = ir.FunctionType(vec, [vec, vec, vec])
    low = ir.Function(module, fma, "llvm.x86.avx512.vpmadd52l.uq.512")
    high = ir.Function(module, fma, "llvm.x86.avx512.vpmadd52h.uq.512")
    rotate = ir.Function(module, fma, f"llvm.fshr.v{WIDTH}i64")
    out_at, count, hi_at, lo_at, a_hi, a_lo, c_hi, c_lo = fn.args
    entry, loop, done = (fn.append_basic_block(n) for n in ("entry", "loop", "done"))
    b = ir.IRBuilder(entry)
    groups = LANES // WIDTH

    def const(value: int) -> ir.Constant:
        return ir.Constant(vec, [value] * WIDTH)

    def splat(x: ir.Value) -> ir.Value:
        v = b.insert_element(ir.Constant(vec, ir.Undefined), x, ir.Constant(i32, 0))
        return b.shuffle_vector(v, ir.Constant(vec, ir.Undefined),
                                ir.Constant(ir.VectorType(i32, WIDTH), [0] * WIDTH))

    def limbs(hi: ir.Value, lo: ir.Value) -> list[ir.Value]:
        """(hi, lo) 64-bit halves -> 52-bit limbs s0, s1, s2."""
        middle = b.or_(b.lshr(lo, const(52)), b.shl(hi, const(12)))
        return [b.and_(lo, const(_M52)), b.and_(middle, const(_M52)), b.lshr(hi, const(40))]

    def halves(s: list[ir.Value]) -> tuple[ir.Value, ir.Value]:
        """Limbs -> (hi, lo) 64-bit halves."""
        return (b.or_(b.lshr(s[1], const(12)), b.shl(s[2], const(40))),
                b.or_(s[0], b.shl(s[1], const(52))))

    def pointer(address: ir.Value, kind: ir.VectorType, offset: int | ir.Value) -> ir.Value:
        """The vector of ``kind`` at element ``offset`` of the array at ``address``."""
        base = b.inttoptr(address, kind.element.as_pointer())
        at = offset if isinstance(offset, ir.Value) else ir.Constant(i64, offset)
        return b.bitcast(b.gep(base, [at]), kind.as_pointer())

    # the step's constants as limbs, the chains' states as limbs
    a = limbs(splat(a_hi), splat(a_lo))
    c = limbs(splat(c_hi), splat(c_lo))
    first = [limbs(b.load(pointer(hi_at, vec, g * WIDTH), align=8),
                   b.load(pointer(lo_at, vec, g * WIDTH), align=8)) for g in range(groups)]
    b.cbranch(b.icmp_signed(">", count, ir.Constant(i64, 1)), loop, done)
    # one block: every chain steps once, its double stored at out[k L + chain]
    b = ir.IRBuilder(loop)
    k = b.phi(i64)
    k.add_incoming(ir.Constant(i64, 1), entry)
    state = [[b.phi(vec) for _ in range(3)] for _ in range(groups)]
    stepped = []
    for g in range(groups):
        for j in range(3):
            state[g][j].add_incoming(first[g][j], entry)
        s0, s1, s2 = state[g]
        r0 = b.call(low, [c[0], s0, a[0]])
        r1 = b.call(low, [b.call(low, [b.call(high, [c[1], s0, a[0]]), s0, a[1]]), s1, a[0]])
        r2 = b.call(high, [b.call(high, [c[2], s0, a[1]]), s1, a[0]])
        r2 = b.call(low, [b.call(low, [b.call(low, [r2, s0, a[2]]), s1, a[1]]), s2, a[0]])
        r1 = b.add(r1, b.lshr(r0, const(52)))  # the carries
        r2 = b.add(r2, b.lshr(r1, const(52)))
        # r2's bits from 24 up weigh 2^128 and more: dropped mod 2^128 by the shifts that
        # read it (hi's << 40; the rotation, which counts mod 64), never carried down
        new = [b.and_(r0, const(_M52)), b.and_(r1, const(_M52)), r2]
        # XSL-RR: rotr64(hi ^ lo, hi >> 58), then (x >> 11) 2^-53
        hi, lo = halves(new)
        v = b.xor(hi, lo)
        x = b.call(rotate, [v, v, b.lshr(new[2], const(18))])
        d = b.fmul(b.sitofp(b.lshr(x, const(11)), dvec),
                   ir.Constant(dvec, [1.0 / 9007199254740992.0] * WIDTH))
        at = b.add(b.mul(k, ir.Constant(i64, LANES)), ir.Constant(i64, g * WIDTH))
        b.store(d, pointer(out_at, dvec, at), align=8)
        stepped.append(new)
    for g in range(groups):
        for j in range(3):
            state[g][j].add_incoming(stepped[g][j], loop)
    k_next = b.add(k, ir.Constant(i64, 1))
    k.add_incoming(k_next, loop)
    b.cbranch(b.icmp_signed("<", k_next, count), loop, done)
    # the last states back, as 64-bit halves
    b = ir.IRBuilder(done)
    last = [[b.phi(vec) for _ in range(3)] for _ in range(groups)]
    for g in range(groups):
        for j in range(3):
            last[g][j].add_incoming(first[g][j], entry)
            last[g][j].add_incoming(stepped[g][j], loop)
    for g in range(groups):
        hi, lo = halves(last[g])
        b.store(hi, pointer(hi_at, vec, g * WIDTH), align=8)
        b.store(lo, pointer(lo_at, vec, g * WIDTH), align=8)
    b.ret_void()


def _machine() -> ll.TargetMachine:
    """LLVM's machine for this CPU (its name and, where LLVM can read them, its features)."""
    ll.initialize_native_target()
    ll.initialize_native_asmprinter()
    try:
        features = ll.get_host_cpu_features().flatten()
    except RuntimeError:
        features = ""
    return ll.Target.from_default_triple().create_target_machine(
        cpu=ll.get_host_cpu_name(), features=features, opt=3)


def _register() -> ll.ExecutionEngine:
    """Compile the module for this CPU and register its two symbols (once per process)."""
    module = ll.parse_assembly(module_ir(CHOICE))
    module.verify()
    engine = ll.create_mcjit_compiler(module, _machine())
    engine.finalize_object()
    for name in (NAME, KIND):
        ll.add_symbol(name, engine.get_function_address(name))
    return engine


def object_code() -> bytes:
    """This process's module as an ELF object (the same IR and machine as the registered
    code), for ``uavbench bench-profile``'s map of function sizes."""
    return _machine().emit_object(ll.parse_assembly(module_ir(CHOICE)))


CHOICE = choice()      # the fill this process takes: kind()'s value
_ENGINE = _register()  # kept alive: the registered addresses are its code
ACTIVE = CHOICE == IFMA  # whether numba's fills take this loop (kind() == 1)
NAMES = {LANES_KIND: "numba's vector lanes", IFMA: "its blocks in AVX-512 IFMA",
         PAIRS: "two scalar chains"}
