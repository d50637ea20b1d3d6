"""The rate function the integrators call: geometry, then exactly the effects a scene names.
Serial, and knows nothing of threads: ``parallel`` runs the block kernels below (``cell_terms``,
``junction_pushes``) on threads, and ``passes`` chooses between the two.

``evaluate_rates`` asks each enabled cell term for (de/da, de/dp) per cell, then turns them and
the junction tensions of the coupling into vertex forces in one scatter pass over the junctions,
with the tension rate of the coupling (zero without it).
"""

from vertex_env._jit import inline_kernel, kernel

from ..geometry import compute_geometry
from ..parameters import MAX_EDGE
from . import (
    AREA,
    CALL_AREA,
    CALL_DIRECTORS,
    CALL_PERIMETER,
    CALL_SHAPE_TENSION,
    EFFECTS,
    NEED_SHAPE,
    PERIMETER,
    SHAPE_TENSION,
    shape_tension,
)

# the registry as (bit, kernel) pairs; the kernels below that iterate them are generated from
# these at import (``_unrolled``): one ``if flags & bit`` block per effect, as hand-written code
# would be, so the registry costs neither speed nor compile time (``numba.literal_unroll``
# over these tuples compiled 18% slower)
CELL_TERMS = tuple((e.FLAG, e.cell_coefficients) for e in EFFECTS
                   if hasattr(e, "cell_coefficients"))
PASSIVE_ENERGIES = tuple((e.FLAG, e.energy) for e in EFFECTS if e.ENERGY == "passive")
LINE_ENERGIES = tuple((e.FLAG, e.energy) for e in EFFECTS if e.ENERGY == "line")
MERGE_HOOKS = tuple((e.FLAG, e.on_merge) for e in EFFECTS if hasattr(e, "on_merge"))
RESOLVE_HOOKS = tuple((e.FLAG, e.on_resolve) for e in EFFECTS if hasattr(e, "on_resolve"))


GENERATED = {}  # name: source of each generated kernel (for readers and tests)


def _unrolled(head, doc, setup, per_entry, tail, entries, tag, indent=4, loop=None):
    """Define (in this module, with this file as its source, so numba caches it here) the
    kernel ``head`` whose body runs ``per_entry`` once for each (bit, kernel) of ``entries``:
    ``{f}`` in it names the kernel, ``{use}`` the hoisted test of the bit. ``loop`` wraps
    the per-entry blocks in a loop."""
    lines = [f"def {head}:", f'    """{doc}"""']
    lines += ["    " + x for x in setup]
    for i, (bit, fn) in enumerate(entries):
        globals()[f"{tag}_{i}"] = fn
        lines.append(f"    use_{tag}_{i} = (flags & {int(bit)}) != 0")
    pad = " " * indent
    if loop:
        lines.append("    " + loop)
    for i in range(len(entries)):
        lines += [pad + x.format(f=f"{tag}_{i}", use=f"use_{tag}_{i}") for x in per_entry]
    lines += [pad + x for x in tail]
    source = "\n".join(lines) + "\n"
    GENERATED[head.partition("(")[0]] = source
    exec(compile(source, __file__, "exec"), globals())


@inline_kernel
def count_geometry(calls, flags):
    """Whether the geometry pass computes directors (an enabled effect needs them); counts
    the director passes in ``calls`` (``work.calls``). Shared by the serial pass below and the
    threaded one."""
    with_shape = (flags & NEED_SHAPE) != 0
    if with_shape:
        calls[CALL_DIRECTORS] += 1
    return with_shape


@inline_kernel
def geometry(tissue, pos, geom, work, params, flags):
    """The geometry pass, with directors only when an enabled effect needs them."""
    with_shape = count_geometry(work.calls, flags)
    return compute_geometry(tissue, pos, geom, params[MAX_EDGE], with_shape)


_unrolled(
    "cell_terms(tissue, geom, work, params, flags, lo, hi)",
    "Rows lo..hi-1 of ``work.cell_terms``: de/da, de/dp summed over the enabled cell terms of "
    "the registry (in its order), and the coupling's zeta * director (2 columns): one cache "
    "line per cell for the junction pass.",
    ["use_tension = (flags & SHAPE_TENSION) != 0", "terms = work.cell_terms"],
    ["if {use}:", "    a, p = {f}(tissue, geom, params, c)", "    da += a", "    dp += p"],
    ["if use_tension:", "    shape_tension.prepare_cell(tissue, geom, c, terms)",
     "terms[c, 0] = da", "terms[c, 1] = dp"],
    CELL_TERMS, "cell_term", indent=8,
    loop="for c in range(lo, hi):\n        da = 0.0\n        dp = 0.0")
cell_terms = kernel(cell_terms)


@inline_kernel
def junction_push(ex, ey, length, along, normal, gamma, zc, zs, use_tension, inv_tau):
    """What junction j does to its two ends: a line tension ``along`` (+ gamma with the
    coupling) along it, the pressure difference ``normal`` across it; returns the pushes on its
    origin and on its end and d gamma/dt. Scalars only: a helper taking arrays would make numba
    count references on every call (four times slower)."""
    inv = 1.0 / length
    tx = ex * inv
    ty = ey * inv
    rate = 0.0
    if use_tension:
        along += gamma
        rate = shape_tension.tension_rate(gamma, zc, zs, tx, ty, inv_tau)
    fa_x = along * tx
    fa_y = along * ty
    fn_x = -normal * ey
    fn_y = normal * ex
    return fa_x + fn_x, fa_y + fn_y, fn_x - fa_x, fn_y - fa_y, rate


@kernel
def junction_forces(alive, he_cell, he_origin, edge, length, terms, tension, use_tension,
                    inv_tau, force, tension_rate):
    """One pass over the junctions, scattering each one's pushes to both ends in junction
    order (the threaded gather, ``parallel.gather_forces``, adds them in the same order); and
    d gamma/dt."""
    force[:, :] = 0.0
    for j in range(alive.shape[0]):
        if alive[j] == 0:
            tension_rate[j] = 0.0
            continue
        left = he_cell[2 * j]
        right = he_cell[2 * j + 1]
        ax, ay, bx, by, rate = junction_push(
            edge[j, 0], edge[j, 1], length[j], terms[left, 1] + terms[right, 1],
            0.5 * (terms[left, 0] - terms[right, 0]), tension[j],
            terms[left, 2] + terms[right, 2], terms[left, 3] + terms[right, 3], use_tension,
            inv_tau)
        tension_rate[j] = rate
        va = he_origin[2 * j]
        vb = he_origin[2 * j + 1]
        force[va, 0] += ax
        force[va, 1] += ay
        force[vb, 0] += bx
        force[vb, 1] += by


@kernel
def junction_pushes(alive, he_cell, edge, length, terms, tension, use_tension, inv_tau,
                    half_force, tension_rate):
    """A block of junctions (slices, see ``geometry.junction_block``): each one's pushes stored
    per half-edge (row 2j on its origin, 2j + 1 on its end) instead of scattered, for the
    threaded gather; and d gamma/dt."""
    for j in range(alive.shape[0]):
        if alive[j] == 0:
            tension_rate[j] = 0.0
            continue
        left = he_cell[2 * j]
        right = he_cell[2 * j + 1]
        ax, ay, bx, by, rate = junction_push(
            edge[j, 0], edge[j, 1], length[j], terms[left, 1] + terms[right, 1],
            0.5 * (terms[left, 0] - terms[right, 0]), tension[j],
            terms[left, 2] + terms[right, 2], terms[left, 3] + terms[right, 3], use_tension,
            inv_tau)
        half_force[2 * j, 0] = ax
        half_force[2 * j, 1] = ay
        half_force[2 * j + 1, 0] = bx
        half_force[2 * j + 1, 1] = by
        tension_rate[j] = rate


@inline_kernel
def count_rates(calls, flags):
    """Count one evaluation of each enabled force term in ``calls`` (``work.calls``; shared
    with the threaded twin)."""
    if flags & AREA:
        calls[CALL_AREA] += 1
    if flags & PERIMETER:
        calls[CALL_PERIMETER] += 1
    if flags & SHAPE_TENSION:
        calls[CALL_SHAPE_TENSION] += 1


@inline_kernel
def evaluate_rates(tissue, geom, work, params, flags, tension, force, tension_rate):
    """Vertex velocities (``force``, overdamped) and d gamma/dt from the geometry in ``geom``.

    Every term of this model acts through junctions: a cell term reports (de/da, de/dp) per
    cell, the coupling a tension per junction; ``junction_forces`` sums them in one pass.
    """
    use_tension = (flags & SHAPE_TENSION) != 0
    count_rates(work.calls, flags)
    cell_terms(tissue, geom, work, params, flags, 0, tissue.cell_he.shape[0])
    inv_tau = shape_tension.rate_constant(params) if use_tension else 0.0
    junction_forces(tissue.junction_alive, tissue.he_cell, tissue.he_origin, geom.edge,
                    geom.length, work.cell_terms, tension, use_tension, inv_tau, force,
                    tension_rate)


_unrolled("passive_energy(tissue, geom, params, flags, tension)",
          "e_VM: the sum of the enabled passive energies of the registry.", ["e = 0.0"],
          ["if {use}:", "    e += {f}(tissue, geom, params, tension)"], ["return e"],
          PASSIVE_ENERGIES, "passive")
_unrolled("line_energy(tissue, geom, params, flags, tension)",
          "The line-tension sum sum_j gamma_j l_j of the enabled effects.", ["e = 0.0"],
          ["if {use}:", "    e += {f}(tissue, geom, params, tension)"], ["return e"],
          LINE_ENERGIES, "line")
_unrolled("after_merge(tissue, params, flags, j)",
          "What a T1 merge of junction ``j`` does to the enabled effects' state (their hooks).",
          [], ["if {use}:", "    {f}(tissue, params, j)"], [], MERGE_HOOKS, "merge_hook")
_unrolled("after_resolve(tissue, params, flags, k)",
          "What the resolution that creates junction ``k`` does to the enabled effects' state.",
          [], ["if {use}:", "    {f}(tissue, params, k)"], [], RESOLVE_HOOKS, "resolve_hook")
passive_energy = inline_kernel(passive_energy)
line_energy = inline_kernel(line_energy)
after_merge = inline_kernel(after_merge)
after_resolve = inline_kernel(after_resolve)


@kernel
def energies(tissue, geom, params, flags, tension):
    """(passive e_VM of the enabled terms, the line-tension sum sum_j gamma_j l_j)."""
    return (passive_energy(tissue, geom, params, flags, tension),
            line_energy(tissue, geom, params, flags, tension))
