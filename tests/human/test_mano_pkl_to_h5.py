#!/usr/bin/python3
"""Tests scripts/mano_pkl_to_h5.py on fake MANO pickles holding chumpy-like and scipy-like
objects (stub classes registered under the real module names, so neither package is
needed), then loads the result with the C++ reader (human_test, ManoFile.LoadsExternalFile).
Exits 77 (skipped) when h5py is missing."""

import argparse
import os
import pickle
import subprocess
import sys
import tempfile
import types

import numpy as np

try:
    import h5py
except ImportError:
    print("h5py not available: skipped")
    sys.exit(77)


def fake_modules():
    """chumpy.ch.Ch and scipy.sparse.csc.csc_matrix look-alikes keeping array state."""
    ch = types.ModuleType("chumpy.ch")

    class Ch:
        def __init__(self, x):
            self.x = np.asarray(x)
            self._dirty_vars = set()  # noise, as in real chumpy objects

    Ch.__module__ = "chumpy.ch"
    Ch.__qualname__ = "Ch"
    ch.Ch = Ch
    sp = types.ModuleType("scipy.sparse.csc")

    class csc_matrix:
        def __init__(self, dense):
            dense = np.asarray(dense)
            data, indices, indptr = [], [], [0]
            for c in range(dense.shape[1]):
                nz = np.nonzero(dense[:, c])[0]
                data.extend(dense[nz, c])
                indices.extend(nz)
                indptr.append(len(data))
            self.data = np.array(data)
            self.indices = np.array(indices, dtype=np.int32)
            self.indptr = np.array(indptr, dtype=np.int32)
            self._shape = dense.shape
            self.maxprint = 50

    csc_matrix.__module__ = "scipy.sparse.csc"
    csc_matrix.__qualname__ = "csc_matrix"
    sp.csc_matrix = csc_matrix
    for name, mod in (("chumpy", types.ModuleType("chumpy")), ("chumpy.ch", ch),
                      ("scipy", types.ModuleType("scipy")), ("scipy.sparse", types.ModuleType("scipy.sparse")),
                      ("scipy.sparse.csc", sp)):
        sys.modules.setdefault(name, mod)
    sys.modules["chumpy.ch"] = ch
    sys.modules["scipy.sparse.csc"] = sp
    return Ch, csc_matrix


def fake_mano(rng, Ch, csc, left_of=None, defect=False):
    V, F = 778, 1538
    vt = rng.uniform(-0.08, 0.08, (V, 3))
    w = rng.uniform(0, 1, (V, 16)) ** 4
    w /= w.sum(axis=1, keepdims=True)
    jr = np.zeros((16, V))
    for j in range(16):
        ids = rng.choice(V, 8, replace=False)
        jr[j, ids] = 1.0 / 8
    sd = rng.normal(0, 0.01, (V, 3, 10))
    pd = rng.normal(0, 0.001, (V, 3, 135))
    if left_of is not None:
        vt = left_of["v_template"].x * np.array([-1, 1, 1])
        sd = left_of["shapedirs"].x.copy()
        if not defect:
            sd[:, 0, :] *= -1
    kintree = np.array([[4294967295, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14], list(range(16))])
    return {
        "v_template": Ch(vt), "f": rng.integers(0, V, (F, 3)).astype(np.uint32), "weights": Ch(w),
        "posedirs": Ch(pd), "shapedirs": Ch(sd), "J_regressor": csc(jr), "kintree_table": kintree,
        "hands_components": rng.normal(0, 1, (45, 45)), "hands_mean": rng.normal(0, 0.1, 45),
        "bs_style": "lbs", "bs_type": "lrotmin", "J": rng.normal(0, 0.05, (16, 3)),
    }, jr


def run(script, *args):
    return subprocess.run([sys.executable, script, *args], capture_output=True, text=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--script", required=True)
    ap.add_argument("--human-test")
    a = ap.parse_args()
    Ch, csc = fake_modules()
    rng = np.random.default_rng(4)
    failures = []

    def check(cond, what):
        if not cond:
            failures.append(what)
            print("FAIL:", what)

    with tempfile.TemporaryDirectory() as d:
        right, jr = fake_mano(rng, Ch, csc)
        left_bad, _ = fake_mano(rng, Ch, csc, left_of=right, defect=True)
        left_ok, _ = fake_mano(rng, Ch, csc, left_of=right, defect=False)
        paths = {}
        for name, obj in (("right", right), ("left_bad", left_bad), ("left_ok", left_ok)):
            paths[name] = os.path.join(d, f"MANO_{name}.pkl")
            with open(paths[name], "wb") as f:
                pickle.dump(obj, f, protocol=0 if name == "left_ok" else 2)  # protocol 0: copyreg._reconstructor
        out_r, out_l = os.path.join(d, "r.h5"), os.path.join(d, "l.h5")
        # the converter must not need chumpy/scipy: run it in a fresh interpreter
        p = run(a.script, "--right", paths["right"], "--out-right", out_r, "--left", paths["left_bad"],
                "--out-left", out_l)
        check(p.returncode == 0, f"conversion failed: {p.stderr}")
        check("left shapedirs defect found" in p.stderr, "defect warning missing")
        with h5py.File(out_r, "r") as h:
            check(h.attrs["format"] == "gala-mano-model", "format attribute")
            check(int(h.attrs["format_version"]) == 1, "format_version attribute")
            check(h.attrs["side"] == "right", "side attribute")
            check(np.array_equal(h["J_regressor"][()], jr), "dense J_regressor equals the sparse one")
            check(np.array_equal(h["v_template"][()], right["v_template"].x), "v_template")
            check(h["posedirs"].shape == (778, 3, 135), "posedirs shape")
            check(h["f"].dtype == np.int32, "faces int32")
            check(list(h["kintree_parents"][()]) == [-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14], "parents")
        with h5py.File(out_l, "r") as h:
            check(h.attrs["left_shapedirs_fix"] == "applied", "left fix recorded")
            sdx = h["shapedirs"][()][:, 0, :]
            check(np.allclose(sdx, -right["shapedirs"].x[:, 0, :]), "left shapedirs x negated")
        p = run(a.script, "--right", paths["right"], "--out-right", out_r, "--left", paths["left_ok"],
                "--out-left", out_l)
        with h5py.File(out_l, "r") as h:
            check(h.attrs["left_shapedirs_fix"] == "not-needed", "correct left model left alone")
        # bad input: a pickle without MANO keys, a non-pickle
        bad = os.path.join(d, "bad.pkl")
        with open(bad, "wb") as f:
            pickle.dump({"v_template": Ch(np.zeros((778, 3)))}, f, protocol=2)
        p = run(a.script, "--right", bad, "--out-right", os.path.join(d, "x.h5"))
        check(p.returncode == 1 and "not a MANO pickle, missing f, weights" in p.stderr, f"missing keys: {p.stderr}")
        with open(bad, "wb") as f:
            f.write(b"not a pickle")
        p = run(a.script, "--right", bad, "--out-right", os.path.join(d, "x.h5"))
        check(p.returncode == 1 and p.stderr.startswith("mano_pkl_to_h5: error:"), f"garbage: {p.stderr}")
        check(not os.path.exists(os.path.join(d, "x.h5")), "no output for bad input")
        p = run(a.script, "--right", paths["right"])
        check(p.returncode == 2, "usage error without output")
        # the C++ reader loads the converted file
        if a.human_test:
            env = dict(os.environ, GALA_MANO_H5=out_r)
            p = subprocess.run([a.human_test, "--gtest_filter=ManoFile.LoadsExternalFile"], env=env,
                               capture_output=True, text=True)
            check(p.returncode == 0 and "[  PASSED  ] 1 test" in p.stdout, f"C++ load failed: {p.stdout}{p.stderr}")
    if failures:
        print(f"{len(failures)} failure(s)")
        return 1
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
