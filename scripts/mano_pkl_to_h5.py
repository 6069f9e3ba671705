#!/usr/bin/python3
"""Converts the official MANO pickles (MANO_RIGHT.pkl, MANO_LEFT.pkl) into gala MANO model
files (HDF5, docs/formats/mano-model.md). Needs only Debian's python3-numpy and
python3-h5py: chumpy and scipy objects in the pickle are replaced by stubs that keep
their array state, so neither package has to be installed.

usage: mano_pkl_to_h5.py --right MANO_RIGHT.pkl --out-right mano_right.h5
                         [--left MANO_LEFT.pkl --out-left mano_left.h5]
With both hands the left shapedirs defect (vchoutas/smplx issue 48) is checked and fixed.
"""

import argparse
import os
import pickle
import sys

import numpy as np

FORMAT = "gala-mano-model"
VERSION = 1
PARENTS = [-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14]


class StubObject:
    """Stands in for any chumpy or scipy class; keeps whatever state the pickle gives."""

    def __init__(self, *args, **kwargs):
        self._args = args
        self._state = {}

    def __setstate__(self, state):
        if isinstance(state, tuple) and len(state) == 2 and isinstance(state[1], dict):
            state = {**(state[0] or {}), **state[1]}  # (dict, slots) form
        self._state = state if isinstance(state, dict) else {"_raw": state}

    def __call__(self, *args, **kwargs):  # some reducers call the class object
        return self


def _stub_class(module, name):
    return type(name, (StubObject,), {"_gala_module": module})


class ManoUnpickler(pickle.Unpickler):
    """Maps chumpy.* and scipy.sparse.* classes to stubs; everything else as usual."""

    def find_class(self, module, name):
        if module.startswith("chumpy") or module.startswith("scipy"):
            return _stub_class(module, name)
        return super().find_class(module, name)


def to_array(value, key):
    """An ndarray from a plain array, a chumpy stub (state 'x') or a scipy sparse stub."""
    if isinstance(value, np.ndarray):
        return value
    if isinstance(value, StubObject):
        st = value._state
        cls = type(value).__name__
        if "x" in st:  # chumpy.Ch keeps its value in x
            return np.asarray(to_array(st["x"], key))
        if {"data", "indices", "indptr"} <= set(st):  # scipy csc/csr
            shape = st.get("_shape", st.get("shape"))
            data, indices, indptr = (np.asarray(st[k]) for k in ("data", "indices", "indptr"))
            dense = np.zeros(shape, dtype=np.float64)
            major = shape[1] if cls.startswith("csc") else shape[0]
            for m in range(major):
                for p in range(indptr[m], indptr[m + 1]):
                    if cls.startswith("csc"):
                        dense[indices[p], m] += data[p]
                    else:
                        dense[m, indices[p]] += data[p]
            return dense
        if {"row", "col", "data"} <= set(st):  # scipy coo
            shape = st.get("_shape", st.get("shape"))
            dense = np.zeros(shape, dtype=np.float64)
            np.add.at(dense, (np.asarray(st["row"]), np.asarray(st["col"])), np.asarray(st["data"]))
            return dense
        raise ValueError(f"{key}: {cls} object from {type(value)._gala_module} has no array state")
    return np.asarray(value)


def load_pickle(path):
    with open(path, "rb") as f:
        data = ManoUnpickler(f, encoding="latin1").load()
    if not isinstance(data, dict):
        raise ValueError(f"{path}: not a MANO pickle (top level is {type(data).__name__}, expected dict)")
    return data


def extract(path):
    """The arrays of one MANO pickle, checked against MANO's shapes."""
    data = load_pickle(path)
    missing = [k for k in ("v_template", "f", "weights", "posedirs", "shapedirs", "J_regressor",
                           "hands_components", "hands_mean") if k not in data]
    if missing:
        raise ValueError(f"{path}: not a MANO pickle, missing {', '.join(missing)}")
    a = {k: to_array(data[k], k) for k in ("v_template", "f", "weights", "posedirs", "shapedirs",
                                           "J_regressor", "hands_components", "hands_mean")}
    a = {k: (v.astype(np.int32) if k == "f" else v.astype(np.float64)) for k, v in a.items()}
    V = a["v_template"].shape[0]
    expect = {"v_template": (V, 3), "weights": (V, 16), "posedirs": (V, 3, 135),
              "shapedirs": (V, 3, 10), "J_regressor": (16, V), "hands_components": (45, 45),
              "hands_mean": (45,)}
    for k, shape in expect.items():
        if a[k].shape != shape:
            raise ValueError(f"{path}: {k} has shape {a[k].shape}, expected {shape}")
    if a["f"].ndim != 2 or a["f"].shape[1] != 3:
        raise ValueError(f"{path}: f has shape {a['f'].shape}, expected (F, 3)")
    for k, v in a.items():
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{path}: {k} has non-finite values")
    if "kintree_table" in data:
        parents = to_array(data["kintree_table"], "kintree_table")[0].astype(np.int64)
        parents = [-1 if (p < 0 or p > 10000) else int(p) for p in parents]  # root is 2^32−1 in MANO
        if parents != PARENTS:
            raise ValueError(f"{path}: kintree_table parents {parents} are not MANO's 16-joint tree")
    return a


def fix_left_shapedirs(left, right):
    """smplx's criterion: a left model whose x shapedirs equal the right's is defective."""
    if np.sum(np.abs(left["shapedirs"][:, 0, :] - right["shapedirs"][:, 0, :])) < 1:
        left["shapedirs"][:, 0, :] *= -1
        return True
    return False


def write(arrays, side, source, shapedirs_fix, out):
    import h5py  # only needed for writing; imported late so --help works without it

    tmp = f"{out}.tmp-{os.getpid()}"
    with h5py.File(tmp, "w") as h:
        h.attrs["format"] = FORMAT
        h.attrs["format_version"] = np.int32(VERSION)
        h.attrs["side"] = side
        h.attrs["units"] = "m"
        h.attrs["source"] = source
        h.attrs["left_shapedirs_fix"] = shapedirs_fix
        for k in ("v_template", "f", "weights", "posedirs", "shapedirs", "J_regressor",
                  "hands_components", "hands_mean"):
            h.create_dataset(k, data=arrays[k])
        h.create_dataset("kintree_parents", data=np.array(PARENTS, dtype=np.int32))
    os.replace(tmp, out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--right", help="MANO_RIGHT.pkl")
    ap.add_argument("--left", help="MANO_LEFT.pkl")
    ap.add_argument("--out-right", help="output .h5 for the right hand")
    ap.add_argument("--out-left", help="output .h5 for the left hand")
    args = ap.parse_args(argv)
    if not (args.right or args.left):
        ap.error("give --right and/or --left")
    if bool(args.right) != bool(args.out_right) or bool(args.left) != bool(args.out_left):
        ap.error("each input needs its output (--out-right, --out-left)")
    try:
        right = extract(args.right) if args.right else None
        left = extract(args.left) if args.left else None
        if right is not None:
            write(right, "right", os.path.basename(args.right), "not-applicable", args.out_right)
        if left is not None:
            if right is not None:
                fixed = fix_left_shapedirs(left, right)
                status = "applied" if fixed else "not-needed"
                if fixed:
                    print(f"mano_pkl_to_h5: warning: left shapedirs defect found in {args.left}: fixed "
                          "(x rows negated)", file=sys.stderr)
            else:
                status = "unchecked"
                print("mano_pkl_to_h5: warning: left model converted without the right one: shapedirs "
                      "defect not checked", file=sys.stderr)
            write(left, "left", os.path.basename(args.left), status, args.out_left)
    except (OSError, ValueError, pickle.UnpicklingError, EOFError) as e:
        print(f"mano_pkl_to_h5: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
