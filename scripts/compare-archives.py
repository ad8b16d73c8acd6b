#!/usr/bin/python3
# Compares two cofsweep archives object by object, value by value (bit for bit), ignoring
# only timing (attributes wall_s, *ns_per_particle_step, created_utc; the /cases column
# wall_s) and the dimension scales' object references (DIMENSION_LIST, REFERENCE_LIST:
# file addresses, different in any two files). Prints the differences; exit 1 if any.
#   /usr/bin/python3 scripts/compare-archives.py a.h5 b.h5
# h5diff of HDF5 1.10 (Debian 12) cannot leave attributes out, so a refactor that must
# keep results bit for bit (the protocol's named phases, issue 22) is shown with this.
import sys, h5py, numpy as np
TIMING = lambda name: name in ("wall_s", "created_utc", "DIMENSION_LIST", "REFERENCE_LIST") or name.endswith("ns_per_particle_step")
diffs = []
def same(a, b):
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        if a.dtype.names:
            return a.dtype == b.dtype and all(same(a[n], b[n]) for n in a.dtype.names if not TIMING(n))
        if a.dtype.kind == 'f':
            return a.shape == b.shape and np.array_equal(a.view(np.uint64) if a.dtype.itemsize == 8 else a, b.view(np.uint64) if b.dtype.itemsize == 8 else b)
        return a.shape == b.shape and np.array_equal(a, b)
    return a == b
def walk(x, y, path):
    for k in sorted(set(x.attrs) | set(y.attrs)):
        if TIMING(k): continue
        if k not in x.attrs or k not in y.attrs or not same(x.attrs[k], y.attrs[k]):
            diffs.append(f"{path} attribute {k}")
    if isinstance(x, h5py.Dataset):
        if not same(x[()], y[()]): diffs.append(f"{path} values")
        return
    for k in sorted(set(x) | set(y)):
        if k not in x or k not in y: diffs.append(f"{path}/{k} only in one"); continue
        walk(x[k], y[k], f"{path}/{k}")
with h5py.File(sys.argv[1]) as a, h5py.File(sys.argv[2]) as b:
    walk(a, b, "")
for d in diffs: print("DIFFERS:", d)
print(f"{sys.argv[1]} vs {sys.argv[2]}: " + ("identical but for timing" if not diffs else f"{len(diffs)} differences"))
sys.exit(1 if diffs else 0)
