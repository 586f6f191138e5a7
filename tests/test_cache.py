"""The guard on numba's disk cache of the compiled kernels: an edited callee is never loaded stale."""

import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from msev_cli import cache

ROOT = Path(__file__).resolve().parents[1]


def fake_kernel(cache_dir, source="nominal/kernels.py"):
    code = SimpleNamespace(co_filename=str(ROOT / "msev_cli" / source))
    return SimpleNamespace(
        stats=SimpleNamespace(cache_path=str(cache_dir)),
        py_func=SimpleNamespace(__code__=code, __qualname__="f"),
    )


PKG = (ROOT / "msev_cli").resolve()


def sources(*packages):
    return [f for name in packages for f in sorted((PKG / name).glob("*.py"))]


def test_a_kernel_depends_on_its_own_package_and_the_packages_it_calls():
    # a plant kernel on the plant's sources only; a trajectory kernel on the trajectory's; a
    # nominal kernel (eq. 31 steps the plant and evaluates Z_nom) on all three
    for source in ("plant/integrate.py", "plant/aerosonde.py", "plant/linearize.py"):
        assert cache.kernel_sources(fake_kernel("x", source)) == sources("plant")
    assert cache.kernel_sources(fake_kernel("x", "trajectory/path.py")) == sources("trajectory")
    nominal = cache.kernel_sources(fake_kernel("x", "nominal/kernels.py"))
    assert nominal == sources("nominal", "plant", "trajectory")
    # the estimator's and the predictor's kernels are self-contained: their own file only
    for module in ("estimation.py", "innovations.py"):
        assert cache.kernel_sources(fake_kernel("x", module)) == [PKG / module]
    assert cache.kernel_sources(fake_kernel("x", "controllers/msev.py")) == [
        *sources("controllers"),
        PKG / "innovations.py",
    ]
    # the compiled loop calls the plant's, the laws', the estimator's and the predictor's kernels
    loop = cache.kernel_sources(fake_kernel("x", "compiled_loop.py"))
    assert loop == [PKG / "compiled_loop.py", *sources("plant"), *sources("controllers"),
                    PKG / "estimation.py", PKG / "innovations.py"]  # fmt: skip
    assert set(cache.compiled_sources()) == {*nominal, *loop}
    assert cache.package_sources("nominal") == nominal
    # so an edit of the nominal or trajectory package leaves the plant's fingerprint alone, and
    # an edit of the controllers the nominal control's
    assert not set(sources("controllers")) & set(nominal)
    assert not set(sources("nominal", "trajectory")) & set(sources("plant"))
    # a kernel outside the listed packages is an error, not a silently unguarded cache
    with pytest.raises(ValueError, match="KERNEL_PACKAGES"):
        cache.kernel_sources(fake_kernel("x", "disturbances.py"))


def test_every_module_with_cached_kernels_is_guarded():
    # every module that defines a cached kernel is in a package of KERNEL_PACKAGES, calls the
    # guard at import, and so do the packages whose kernels its kernels call
    # (the plant's kernels are compiled by the decorator of msev_cli/plant/jit.py)
    kernels = {p for p in PKG.rglob("*.py")
               if "cache=True)" in p.read_text() or "@plant_kernel" in p.read_text()}  # fmt: skip
    assert kernels >= {PKG / "nominal" / "kernels.py", PKG / "trajectory" / "path.py",
                       PKG / "plant" / "integrate.py"}  # fmt: skip
    for path in kernels:
        home = path.name if path.parent == PKG else path.parent.name
        assert home in cache.KERNEL_PACKAGES, path
        assert "drop_stale_kernels(" in path.read_text(), path
    inlined = {PKG / "plant" / "params.py", PKG / "plant" / "state.py"}
    assert kernels | inlined <= set(cache.compiled_sources())
    nominal = (PKG / "nominal" / "kernels.py").read_text()
    assert "from ..plant import integrate" in nominal and "from ..trajectory.path import" in nominal
    assert set(cache.KERNEL_PACKAGES["nominal"]) == {"plant", "trajectory"}


def test_the_fingerprint_changes_with_any_file(tmp_path):
    files = [tmp_path / "a.py", tmp_path / "b.py"]
    for f in files:
        f.write_text("x = 1\n")
    before = cache.code_fingerprint(files)
    files[1].write_text("x = 2\n")
    assert cache.code_fingerprint(files) != before


@pytest.mark.parametrize("home", ["nominal/kernels.py", "plant/integrate.py"])
@pytest.mark.parametrize(
    ("stamp", "dropped"),
    [("old-code", True), (None, True), ("current", False)],  # current: the present fingerprint
)
def test_stale_cache_files_of_msev_kernels_are_deleted_and_the_stamp_renewed(
    tmp_path, monkeypatch, home, stamp, dropped
):
    monkeypatch.setattr(cache, "_checked", set())
    kernel = fake_kernel(tmp_path, home)
    module = Path(home).stem
    ours = [f"{module}.step-202.py311.nbi", f"{module}.step-202.py311.1.nbc",
            f"{module}.predict-216.py311.nbi"]  # fmt: skip
    theirs = ["otherpkg.f-1.py311.nbi", f"{module}.py"]
    for name in ours + theirs:
        (tmp_path / name).write_text("x")
    fingerprint = cache.code_fingerprint(cache.kernel_sources(kernel))
    if stamp is not None:
        (tmp_path / cache.STAMP_NAME).write_text(fingerprint if stamp == "current" else stamp)
    assert cache.drop_stale_kernels(kernel) is dropped
    left = {p.name for p in tmp_path.iterdir()} - {cache.STAMP_NAME}
    assert left == (set(theirs) if dropped else set(ours + theirs))
    assert (tmp_path / cache.STAMP_NAME).read_text() == fingerprint
    for name in ours:  # once per process and directory
        (tmp_path / name).write_text("x")
    (tmp_path / cache.STAMP_NAME).write_text("old-code")
    assert cache.drop_stale_kernels(kernel) is False


DERIVATIVES = """
import numpy as np
from msev_cli import state
from msev_cli.plant import load
ac = load("aerosonde")
x = np.zeros(12); x[state.U] = 25.0; x[state.Z] = -100.0
print(repr(ac.derivatives(0.0, x, [0.0, -0.1, 0.0]).tolist()))
"""


def test_an_edited_callee_in_another_file_is_not_loaded_stale(tmp_path):
    # integrate.airframe_derivatives inlines aerosonde.density; numba alone would reload the
    # cached integrate kernel after aerosonde.py changes, with the old density in it.
    src = tmp_path / "src"
    ignore = shutil.ignore_patterns("__pycache__")
    shutil.copytree(ROOT / "msev_cli", src / "msev_cli", ignore=ignore)
    shutil.copytree(ROOT / "conf", src / "msev_cli" / "conf", ignore=ignore)

    def derivatives(cache_dir=None):
        env = {**os.environ, "PYTHONPATH": str(src)}
        env.pop("NUMBA_CACHE_DIR", None)
        if cache_dir is not None:
            env["NUMBA_CACHE_DIR"] = str(cache_dir)
        out = subprocess.run([sys.executable, "-c", DERIVATIVES], cwd=tmp_path, env=env,
                             capture_output=True, text=True, check=True)  # fmt: skip
        return np.array(eval(out.stdout))  # noqa: S307 - our own repr of a list of floats

    first = derivatives()
    assert list((src / "msev_cli" / "plant" / "__pycache__").glob("integrate.*.nbi"))
    aerosonde = src / "msev_cli" / "plant" / "aerosonde.py"
    text = aerosonde.read_text()
    assert text.count("    rho = params[RHO]\n") == 1
    aerosonde.write_text(text.replace("    rho = params[RHO]\n", "    rho = 2.0 * params[RHO]\n"))
    edited = derivatives()
    fresh = derivatives(cache_dir=tmp_path / "fresh-cache")
    assert not np.allclose(edited, first)
    np.testing.assert_array_equal(edited, fresh)


def test_the_prior_cache_is_keyed_on_the_code_that_identifies_it(tmp_path, monkeypatch):
    from msev_cli import prior

    calls = []

    def identify(aircraft, nominal, T, order, seed, **settings):
        calls.append(order)
        return np.arange(3.0 * order)

    monkeypatch.setattr(prior, "identify_prior", identify)
    monkeypatch.setattr(prior, "linearized_time_constants", lambda a, n, T: np.ones(4))
    args = (None, None, "nominal-key", 0.5, 2, {"samples": 50, "dither_std": 0.01}, tmp_path)
    assert prior.load_or_compute(*args)[2] is False
    theta, tau, hit = prior.load_or_compute(*args)
    assert hit and calls == [2]
    np.testing.assert_array_equal(theta, np.arange(6.0))
    monkeypatch.setattr(prior, "code_fingerprint", lambda files: "edited estimator")
    assert prior.load_or_compute(*args)[2] is False and calls == [2, 2]
