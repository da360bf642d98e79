"""The kernel's compile options: what its speed rests on, checked where numba can break it."""

import re

import numpy as np
import pytest
from numba import njit

from msenv.physics import INTEGRATORS, kernels
from msenv.physics.kernels import DistinctArrays as _DistinctArrays
from msenv.physics.kernels import integrators
from msenv.physics.kernels.stages import base, contact, floor, springs


def _add(a, b):
    for i in range(a.shape[0]):
        a[i] += b[i]


def _noalias_pointers(dispatcher) -> set[str]:
    """Names of the pointer arguments marked noalias in the compiled function's definition."""
    ir = next(iter(dispatcher.inspect_llvm().values()))
    define = next(line for line in ir.splitlines() if line.startswith("define") and "_add" in line)
    return set(re.findall(r'noalias[^,%]*%"?([\w.]+)', define))


def test_distinct_arrays_pipeline_marks_array_data_noalias():
    plain, distinct = njit(_add), njit(pipeline_class=_DistinctArrays)(_add)
    a, b = np.zeros(5), np.arange(5.0)
    plain(a, b)
    distinct(a, b)
    np.testing.assert_array_equal(a, 2 * np.arange(5.0))
    marked = _noalias_pointers(distinct) - _noalias_pointers(plain)
    # Each array's data pointer (arg.<name>.4 in numba's array layout) is among the marked.
    assert {"arg.a.4", "arg.b.4"} <= marked, marked


def test_hot_kernels_compile_with_the_distinct_arrays_pipeline():
    chunks = [chunk for chunk, _ in kernels.SCHEMES.values()]
    stages = [base.add_base, floor.add_floor, springs.spring_jacobians, floor.floor_jacobian,
              contact.add_contact]
    for function in (*chunks, *kernels.SINGLE.values(), *stages, integrators._explicit_substep,
                     kernels._relative_rows, kernels.centroid):
        assert function._compiler.pipeline_class is _DistinctArrays


def test_kernels_called_only_from_kernels_compile_no_wrappers_for_python():
    # The wrappers unbox every array of the tuple arguments: code compiled at every cold start
    # and never run. Python calls the chunk kernels, set_actuation and rest_lengths_now only.
    from numba.core.registry import CPUDispatcher

    from msenv.physics.kernels import health
    from msenv.physics.kernels.stages import bending, dihedral, muscles

    entries = {"set_actuation", "rest_lengths_now",
               *(f.py_func.__name__ for f, _ in kernels.SCHEMES.values()),
               *(f.py_func.__name__ for _, f in kernels.SCHEMES.values()),
               *(f.py_func.__name__ for f in kernels.SINGLE.values())}
    inner = [f for module in (integrators, health, base, bending, contact, dihedral, floor,
                              muscles, springs)
             for f in vars(module).values()
             if isinstance(f, CPUDispatcher) and f.__module__ == module.__name__
             and f.targetoptions.get("inline", "never") == "never"
             and f.py_func.__name__ not in entries]
    assert len(inner) > 20
    assert [f.py_func.__name__ for f in inner
            if not f.targetoptions.get("no_cpython_wrapper")] == []


def _force_storage(sim, particle, value):
    """Write `value` into a particle's y coordinate behind the setters' checks, as a kernel
    bug or a future input path might."""
    sim._x[particle, 1, 0] = value


def test_a_frozen_body_whose_forces_are_not_finite_stays_finite():
    # At y = 1e300 the spring lengths overflow: the forces are inf and NaN. The body is
    # flagged, put back and frozen; its frozen update (0 x inf) must not leak NaN.
    from msenv.physics import Body, PhysicsParams, Simulator

    for integrator in ("euler", "semi-implicit", "rk4", "implicit"):
        sim = Simulator(Body.cube(), PhysicsParams(integrator=integrator), num_envs=2)
        _force_storage(sim, 3, 1e300)
        for _ in range(3):
            sim.step(5)
            assert sim.unstable.tolist() == [True, False], integrator
            assert np.isfinite(sim.x).all() and np.isfinite(sim.v).all(), integrator
            assert np.isfinite(sim.contact_force()).all(), integrator
            assert np.isfinite(sim.peak_contact_force()).all(), integrator
        assert sim.x[0, 3, 1] == 1e300  # put back exactly where it was


def _fresh_llvm(dispatcher, args, **changes) -> str:
    """The LLVM IR of `dispatcher` compiled anew (cached code cannot be inspected) with its own
    options, changed by `changes`, for `args`."""
    options = {**dispatcher.targetoptions, "cache": False, **changes}
    options.pop("nopython", None)
    copy = njit(**options)(dispatcher.py_func)
    copy(*args)
    return "\n".join(copy.inspect_llvm().values())


def test_the_stepping_kernels_count_no_references():
    # Reference counting of the grouped arrays made a substep of one cube 1.45x as slow: the
    # kernels that step compile without it (they allocate nothing).
    from msenv.physics import Body, Simulator

    sim = Simulator(Body.cube())
    args = (*sim._kernel_args, 1, 0, 1)
    chunk = kernels.SCHEMES["semi-implicit"][0]
    assert "NRT_incref" not in _fresh_llvm(chunk, args)
    assert "NRT_incref" in _fresh_llvm(chunk, args, _nrt=True)  # what the option prevents


def _fresh_asm(dispatcher, args) -> str:
    """The assembly of `dispatcher` compiled anew (as _fresh_llvm) for `args`."""
    options = {**dispatcher.targetoptions, "cache": False}
    options.pop("nopython", None)
    copy = njit(**options)(dispatcher.py_func)
    copy(*args)
    return "\n".join(copy.inspect_asm().values())


# AT&T syntax: a masked store's memory operand comes last (a masked load's first).
_MASKED_STORE = re.compile(r"vmaskmovp[sd]\s+%[xy]mm\d+,\s*%[xy]mm\d+,\s*[^%\s]")


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_the_stepping_kernels_store_their_running_maxima_unmasked(integrator):
    # `a[i] = max(a[i], y)` vectorized as a masked store (vmaskmov), many times slower than a
    # plain store on AMD's cores; the kernels write max(a[i], y) + 0.0 (layout.py).
    from msenv.physics import Body, PhysicsParams, Simulator

    sim = Simulator(Body.cube(), PhysicsParams(integrator=integrator), num_envs=16)
    asm = _fresh_asm(kernels.SCHEMES[integrator][0], (*sim._kernel_args, 16, 0, 16))
    if "ymm" not in asm:
        pytest.skip("no 256-bit vectors on this CPU: nothing is vectorized to mask")
    assert not _MASKED_STORE.findall(asm)


def _stacked_cubes():
    from msenv.physics import Body, Simulator

    sim = Simulator(Body.combine(Body.cube(), Body.cube().translated((0.0, 1.04, 0.0))))
    sim.step()  # compiles the contact stage and gives the kernels its address
    return sim


def test_a_scene_kernel_calls_the_contact_stage_compiled_on_its_own():
    # Linked into the kernels, contact's code was optimized again at every level that calls
    # it (substep, chunk, threaded entry): most of a scene's cold compile.
    sim = _stacked_cubes()
    chunk = kernels.SCHEMES["semi-implicit"][0]
    llvm = _fresh_llvm(chunk, (*sim._kernel_args, 1, 0, 1))
    defined = re.findall(r'^define [^@]*@"?([^"(]+)', llvm, re.MULTILINE)
    assert any("_explicit_substep" in name for name in defined)  # its callees are linked in
    assert not any("add_contact" in name or "face_walk" in name for name in defined)


def _fresh_add_contact():
    """add_contact compiled anew for a scene's types, and that signature."""
    _stacked_cubes()
    signature = next(iter(contact.add_contact.overloads))
    options = {**contact.add_contact.targetoptions, "cache": False}
    options.pop("nopython", None)
    copy = njit(**options)(contact.add_contact.py_func)
    copy.compile(signature)
    return copy, signature


def test_the_contact_stage_calls_its_walks_compiled_on_their_own():
    # Linked in, the walks' code (most of contact's) was optimized once more in add_contact.
    copy, signature = _fresh_add_contact()
    defined = re.findall(r'^define [^@]*@"?([^"(]+)', copy.inspect_llvm(signature), re.MULTILINE)
    assert any("_prism_boxes" in name for name in defined)  # its small callees are linked in
    assert not any("walk" in name or "_face_forces" in name or "_edge_forces" in name
                   for name in defined)


def test_the_contact_stages_box_bounds_and_unions_are_stored_unmasked():
    # Its boxes' running minima and maxima (_bounds, _refit, in add_contact's module), as
    # the stepping kernels' maxima.
    copy, signature = _fresh_add_contact()
    asm = copy.inspect_asm(signature)
    if "ymm" not in asm:
        pytest.skip("no 256-bit vectors on this CPU: nothing is vectorized to mask")
    assert "vminpd" in asm  # the unions are vectorized
    assert not _MASKED_STORE.findall(asm)


def test_a_kernel_calling_contact_with_other_types_than_it_was_compiled_for_does_not_compile():
    import pytest
    from numba.core.errors import TypingError

    from msenv.physics.kernels.stages.contact import contact_stage

    @njit
    def call(state, topology, prm, nb, b0, b1, f, boxes, function):
        contact_stage(state, topology, prm, nb, b0, b1, f, boxes, function)

    state, _, topology, prm, buffers = _stacked_cubes()._kernel_args
    f = buffers[0][0].astype(np.float32)  # a call at the address with these would be wrong
    with pytest.raises(TypingError, match="add_contact is not compiled for the kernel's"):
        call(state, topology, prm, 1, 0, 1, f, buffers[6], buffers[7])


def test_the_fold_elements_atan2_is_numpys_within_2_ulp():
    # The fold stage's own atan2 (vectorizable, unlike libm's): every quadrant, magnitudes
    # over 26 decades, the axes, both zeros, subnormal and huge values, against numpy's
    # (within 2 ulp of glibc's here; 3 allowed, as numpy may take SVML's, itself within 1
    # ulp, on a CPU with AVX-512); NaN or an inf gives NaN.
    from msenv.physics.kernels.stages.dihedral import atan2

    @njit
    def evaluate(y, x, out):
        for i in range(y.size):
            out[i] = atan2(y[i], x[i])

    rng = np.random.default_rng(0)
    size = 200_000
    angle = rng.uniform(-np.pi, np.pi, size)
    scale = np.exp(rng.uniform(-30.0, 30.0, size))
    special = np.array([0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300, 5e-324, 1e300, -1e300])
    y = np.concatenate([scale * np.sin(angle), rng.standard_normal(size) * scale,
                        np.repeat(special, special.size)])
    x = np.concatenate([scale * np.cos(angle), rng.standard_normal(size),
                        np.tile(special, special.size)])
    got = np.empty_like(y)
    evaluate(y, x, got)
    expected = np.arctan2(y, x)
    ulps = np.abs(got - expected) / np.spacing(np.maximum(np.abs(expected), 1e-300))
    assert ulps.max() <= 3.0
    assert (np.signbit(got) == np.signbit(expected)).all()  # the signs of zero and pi too
    y = np.array([np.nan, 1.0, np.nan, np.inf, 1.0, -np.inf, np.inf])
    x = np.array([1.0, np.nan, np.nan, 1.0, -np.inf, 0.0, np.inf])
    nan = np.empty(y.size)
    evaluate(y, x, nan)
    assert np.isnan(nan).all()
