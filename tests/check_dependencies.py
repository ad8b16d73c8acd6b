#!/usr/bin/env python3
"""The dependency rule of docs/architecture.md, checked on every source file of src/.

The table in section 1 of docs/architecture.md lists each library's folder, what it
"links" and what it "must not know about". This script reads that table and fails (exit
1, one line per violation: file, line, include, the rule it breaks) when
  - a file includes a header of a project library that its own library does not link,
    directly or through the libraries it links (the closure of the "links" column), or
  - a file includes something its library must not know about (the words of the last
    column, mapped to includes by MUST_NOT_KNOW below; a word it does not know is an
    error, so the table stays checkable).

  python3 tests/check_dependencies.py SRC_DIR ARCHITECTURE_MD            # the check
  python3 tests/check_dependencies.py SRC_DIR ARCHITECTURE_MD --self-test

--self-test shows that the check can fail: it checks the same tree with one wrong
include added in memory to each of three files (the archive reaching into the engine,
the measured-data reader into the observables that depend on it, the engine into the
HDF5 archive) and passes only if each is reported. How it was checked by hand, once
(2026-12-22): `#include "dem/world.h"` added to src/io/store/archive.cpp made the check
print
  src/io/store/archive.cpp:25: "dem/world.h": store must not know about the engine
  12 libraries, 126 files: 1 includes break the rule
and exit 1 (store links dem through shear, so only its "must not know" column forbids
it); removed again, it passes.
"""
import re
import sys
from pathlib import Path

# What a "must not know about" word forbids: include patterns (regular expressions on the
# text between the quotes or angle brackets).
MUST_NOT_KNOW = {
    "MPI": [r"^mpi\.h$", r"^boost/mpi"],
    "HDF5": [r"^hdf5", r"^H5"],
    "TOML": [r"^toml\+\+"],
    "the CLI": [r"^app/", r"^CLI/"],
    "the engine": [r"^dem/"],
    "the physics": [r"^dem/"],
    "the contact physics": [r"^dem/contact/"],
    "the physics' details": [r"^dem/contact/"],
    "the shear test": [r"^shear/", r"^servo/"],
    "how features are measured": [r"^observe/", r"^measured/"],
    "Eigen": [r"^Eigen/"],
    # "anything else" / "everything else": any other project library (handled below).
}
EVERYTHING_ELSE = {"anything else", "everything else"}
# Libraries outside the project that a "links" entry may name.
EXTERNAL = {"HDF5", "zlib", "Boost", "Boost.MPI", "toml++", "Eigen", "CLI11", "nothing"}

ROW = re.compile(r"^\|\s*`src/([a-z/]+)`\s*\|(.*)\|(.*)\|(.*)\|\s*$")
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')


def read_table(markdown):
    """[(library, folder, links, must_not)] in the table's order."""
    rows = []
    for line in Path(markdown).read_text(encoding="utf-8").splitlines():
        m = ROW.match(line)
        if not m:
            continue
        folder = m.group(1).rstrip("/")
        library = folder.split("/")[-1]
        links = [w.strip() for w in m.group(3).split(",") if w.strip()]
        must_not = [w.strip() for w in m.group(4).split(",") if w.strip()]
        rows.append((library, folder, links, must_not))
    if not rows:
        sys.exit(f"{markdown}: no table rows of the form | `src/...` | owns | links | must not know about |")
    return rows


def rules(rows):
    """library -> (allowed project libraries, forbidden patterns with their word)."""
    names = [r[0] for r in rows]
    direct = {}
    problems = []
    for k, (library, _, links, _) in enumerate(rows):
        if links == ["all of the above"]:
            direct[library] = set(names[:k])
            continue
        project = set()
        for word in links:
            if word in names:
                project.add(word)
            elif word not in EXTERNAL:
                problems.append(f"architecture table: {library} links '{word}', which is neither a library "
                                f"of the table nor a known external one ({', '.join(sorted(EXTERNAL))})")
        direct[library] = project

    def closure(library, seen=None):
        seen = set() if seen is None else seen
        for other in direct[library]:
            if other not in seen:
                seen.add(other)
                closure(other, seen)
        return seen

    out = {}
    for library, _, _, must_not in rows:
        forbidden = []
        for word in must_not:
            if word in EVERYTHING_ELSE:
                forbidden.append(("everything else", None))
            elif word in MUST_NOT_KNOW:
                forbidden += [(word, re.compile(p)) for p in MUST_NOT_KNOW[word]]
            else:
                problems.append(f"architecture table: {library} must not know about '{word}', a word this "
                                f"check does not know (add it to MUST_NOT_KNOW in tests/check_dependencies.py)")
        out[library] = (closure(library) | {library}, forbidden)
    return out, problems


def violations(src, rows, extra_includes=None):
    """Every broken rule, as text; extra_includes: {relative path: [include text]} added in memory."""
    table, problems = rules(rows)
    names = {r[0] for r in rows}
    found = list(problems)
    for library, folder, _, _ in rows:
        allowed, forbidden = table[library]
        for path in sorted((Path(src) / folder).rglob("*")):
            if path.suffix not in (".h", ".cpp", ".in") or not path.is_file():
                continue
            relative = path.relative_to(Path(src).parent).as_posix()
            lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
            includes = [(n + 1, m.group(1), m.group(2)) for n, line in enumerate(lines) if (m := INCLUDE.match(line))]
            for text in (extra_includes or {}).get(relative, []):
                includes.append((len(lines) + 1, '"', text))
            for number, bracket, target in includes:
                shown = f'"{target}"' if bracket == '"' else f"<{target}>"
                broken = []
                first = target.split("/")[0]
                project = bracket == '"' and "/" in target and first in names
                if project and first not in allowed:
                    broken.append(f"{library} does not link {first} (it links: "
                                  f"{', '.join(sorted(allowed - {library})) or 'nothing'})")
                for word, pattern in forbidden:
                    if pattern is None:
                        if project and first != library:
                            broken.append(f"{library} must not know about anything else")
                    elif pattern.search(target):
                        broken.append(f"{library} must not know about {word}")
                if broken:
                    found.append(f"{relative}:{number}: {shown}: " + "; and ".join(dict.fromkeys(broken)))
    return found


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    src, markdown = sys.argv[1], sys.argv[2]
    rows = read_table(markdown)
    if "--self-test" in sys.argv[3:]:
        wrong = {"src/io/store/archive.cpp": ["dem/world.h"],
                 "src/io/measured/rheocompass.cpp": ["observe/yield_locus.h"],
                 "src/dem/world.cpp": ["store/archive.h"]}
        found = violations(src, rows, wrong)
        status = 0
        for path, (include,) in wrong.items():
            hits = [v for v in found if v.startswith(path + ":") and f'"{include}"' in v]
            print(("caught  " if hits else "MISSED  ") + (hits[0] if hits else f'{path}: "{include}"'))
            status |= not hits
        extra = [v for v in found if not any(v.startswith(p + ":") and f'"{i[0]}"' in v for p, i in wrong.items())]
        for v in extra:
            print("the tree itself breaks the rule: " + v)
        return 1 if status or extra else 0
    found = violations(src, rows)
    for v in found:
        print(v)
    checked = sum(1 for r in rows for p in (Path(src) / r[1]).rglob("*") if p.suffix in (".h", ".cpp"))
    print(f"{len(rows)} libraries, {checked} files: " + (f"{len(found)} includes break the rule" if found else
                                                         "every include follows docs/architecture.md"))
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
