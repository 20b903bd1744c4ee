"""Compiled multibody samples (pedi_opt.kick.compiled): the C library computes what CasADi's VM
computes, is found again by its key, is built once in the background, and the whole-kick NLP's
derivatives are the same with it as without."""

from __future__ import annotations

import time

import casadi as ca
import numpy as np
import pytest

from pedi_opt.kick import compiled

pytestmark = pytest.mark.skipif(compiled.compiler() is None, reason="no C compiler")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PEDI_OPT_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("PEDI_OPT_COMPILE", raising=False)
    return tmp_path


def _small_functions(scale: float = 1.0):
    """A two-link arm's tip and its derivatives, laid out as a sample library's three functions."""
    z = ca.SX.sym("z", 4)
    q, dq = z[:2], z[2:]
    tip = ca.vertcat(ca.cos(q[0]) + 0.7 * ca.cos(q[0] + q[1]), ca.sin(q[0]) + 0.7 * ca.sin(q[0] + q[1]))
    y = scale * ca.vertcat(tip, ca.jtimes(tip, q, dq))
    w = ca.SX.sym("w", y.shape[0])
    J, H = ca.jacobian(y, z), ca.triu(ca.hessian(ca.dot(w, y), z)[0])
    funcs = {"sample": ca.Function("sample", [z], [y]),
             "sample_jac": ca.Function("sample_jac", [z], [ca.vertcat(*J.nonzeros())]),
             "sample_hess": ca.Function("sample_hess", [z, w], [ca.vertcat(*H.nonzeros())])}
    meta = {"nz": 4, "ny": 4, "jac_sp": J.sparsity().serialize(), "hess_sp": H.sparsity().serialize()}
    return funcs, meta


def _same_outputs(funcs: dict, lib: compiled.SampleLibrary, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(5):
        z, w = rng.standard_normal(4), rng.standard_normal(4)
        for name, args in (("sample", (z,)), ("sample_jac", (z,)), ("sample_hess", (z, w))):
            ref = np.array(funcs[name](*args), float).ravel()
            got = np.array(lib.functions[name](*args), float).ravel()
            np.testing.assert_allclose(got, ref, rtol=1e-14, atol=1e-14)


def test_compiled_library_computes_what_the_vm_computes_and_is_found_again(cache):
    funcs, meta = _small_functions()
    key = compiled.sample_key(funcs["sample"])
    assert compiled.load(key) is None
    lib = compiled.compile_now(key, funcs, meta)
    assert lib.status == "compiled" and lib.usable, lib.status
    _same_outputs(funcs, lib)
    again = compiled.load(key)
    assert again is not None and again.status == "loaded"
    assert again.meta["nz"] == 4
    assert ca.Sparsity.deserialize(again.meta["hess_sp"]) == ca.Sparsity.deserialize(meta["hess_sp"])
    _same_outputs(funcs, again, seed=1)


def test_the_key_names_the_function():
    a, _ = _small_functions(1.0)
    b, _ = _small_functions(1.0)
    c, _ = _small_functions(2.0)
    assert compiled.sample_key(a["sample"]) == compiled.sample_key(b["sample"])
    assert compiled.sample_key(a["sample"]) != compiled.sample_key(c["sample"])


def test_two_libraries_in_one_process_keep_their_own_functions(cache):
    """Each library's C symbols carry its key: loading a second one does not rebind the first."""
    libs = []
    for scale in (1.0, 3.0):
        funcs, meta = _small_functions(scale)
        libs.append((funcs, compiled.compile_now(compiled.sample_key(funcs["sample"]), funcs, meta)))
    for funcs, lib in libs:
        _same_outputs(funcs, lib)


def test_background_compilation_lands_in_the_cache_once(cache):
    funcs, meta = _small_functions(5.0)
    key = compiled.sample_key(funcs["sample"])
    first = compiled.compile_in_background(key, funcs, meta, notify=False)
    assert first.status == "compiling" and not first.usable
    # while the lock is held a second request does not start another gcc
    second = compiled.compile_in_background(key, funcs, meta, notify=False)
    assert second.status == "compiling"
    deadline = time.monotonic() + 120
    while compiled.load(key) is None and time.monotonic() < deadline:
        time.sleep(0.2)
    lib = compiled.load(key)
    assert lib is not None, (cache / f"samples-{key}.log").read_text()
    _same_outputs(funcs, lib)
    while (cache / f"samples-{key}.lock").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not (cache / f"samples-{key}.lock").exists()
    assert not list(cache.glob("build-*")), "the build folder is removed"


def test_a_failed_compilation_is_said_and_not_retried_in_the_background(cache, monkeypatch):
    """A failing gcc (here: an unknown linker flag) leaves no library; the background path marks it
    and does not start gcc again; ``wait`` tries again and names gcc's output."""
    monkeypatch.setattr(compiled, "CFLAGS", (*compiled.CFLAGS, "-Wl,--no-such-linker-flag"))
    funcs, meta = _small_functions(7.0)
    key = compiled.sample_key(funcs["sample"])
    assert compiled.compile_in_background(key, funcs, meta).status == "compiling"
    deadline = time.monotonic() + 120
    while (cache / f"samples-{key}.lock").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert compiled.load(key) is None
    assert (cache / f"samples-{key}.failed").exists()
    again = compiled.compile_in_background(key, funcs, meta)
    assert again.status.startswith("unavailable: its compilation failed") and not again.usable
    now = compiled.compile_now(key, funcs, meta)
    assert now.status.startswith("unavailable: gcc failed")
    assert "no-such-linker-flag" in (cache / f"samples-{key}.log").read_text()


def test_mode_never_and_the_environment(cache, monkeypatch):
    assert compiled.compile_mode("auto") == "auto"
    monkeypatch.setenv("PEDI_OPT_COMPILE", "never")
    assert compiled.compile_mode("auto") == "never"
    assert compiled.compile_mode("wait") == "wait"  # an explicit mode is the user's
    with pytest.raises(ValueError):
        compiled.compile_mode("sometimes")


def test_problem_field_rejects_an_unknown_mode():
    from pedi_opt.exceptions import ProblemFileError
    from pedi_opt.problem import load_problem

    with pytest.raises(ProblemFileError, match="compile"):
        load_problem("problems/gr001_paper.yaml").with_updates({"solver.compile": "sometimes"})


@pytest.mark.slow
def test_nlp_adopts_the_background_compiled_samples_with_the_same_derivatives(cache):
    """GR-001's whole-kick NLP, in an empty cache with the default ``auto``: its first solve runs on
    the VM while gcc compiles in the background (about 1-2 min); the next solve of the same NLP
    switches to the compiled library, whose Jacobian and Lagrangian Hessian equal the VM's, and a
    new NLP of the robot loads it without deriving the sample functions."""
    from pedi_opt import build_kick_nlp
    from pedi_opt.kick.nlp import SampledDerivatives

    nlp = build_kick_nlp("problems/gr001_paper.yaml")
    nlp.solve({"max_iter": 1})
    assert nlp.sample_library == "compiling"
    sd = nlp._sampled[1]
    hess_vm, jac_vm = sd.hess_lag, sd.jac_g
    deadline = time.monotonic() + 900
    while compiled.load(sd.library.key) is None and time.monotonic() < deadline:
        time.sleep(1.0)
    nlp.solve({"max_iter": 1})
    assert nlp.sample_library == "loaded" and nlp._sampled[1] is sd
    o = nlp.opti
    rng = np.random.default_rng(3)
    x0 = np.array(o.debug.value(o.x, o.initial())).ravel() * (1 + 0.01 * rng.standard_normal(o.nx))
    p0, lam = np.array(o.value(o.p)).ravel(), rng.standard_normal(o.ng)
    h_vm, h_cc = (np.array(ca.densify(h(x0, p0, 0.7, lam))) for h in (hess_vm, sd.hess_lag))
    np.testing.assert_allclose(h_cc, h_vm, rtol=1e-13, atol=1e-13 * np.abs(h_vm).max())
    (g_vm, j_vm), (g_cc, j_cc) = jac_vm(x0, p0), sd.jac_g(x0, p0)
    np.testing.assert_allclose(np.array(g_cc), np.array(g_vm), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(np.array(ca.densify(j_cc)), np.array(ca.densify(j_vm)), rtol=1e-13, atol=1e-13)
    again = SampledDerivatives(o.x, o.p, o.f, o.g, nlp.sample_fn, nlp._sample_calls, compile="auto")
    assert again.library.status == "loaded"
    assert SampledDerivatives(o.x, o.p, o.f, o.g, nlp.sample_fn, nlp._sample_calls,
                              compile="never").library.status == "vm"
