#!/bin/bash
# The installed cofsweep (cmake --install of the build into a temporary prefix): the
# binary, the configs, the Slurm scripts, the documents, the man page and the bash
# completion in their places; the completion offers every subcommand; the man page
# documents every subcommand; the .deb (cpack) holds the same files; and the quick
# default runs from an unrelated folder with the installed binary under mpirun.
#
#   bash tests/app/test_install.sh BUILD_DIR
#
# Exit code 0 if everything passed. The temporary folder is removed after a pass and
# kept (its path printed) after a failure.
set -euo pipefail
if (($# != 1)); then
    echo "usage: $0 BUILD_DIR" >&2
    exit 2
fi
build=$(realpath "$1")
root=$(mktemp -d /tmp/cofsweep-install-test.XXXXXX)
prefix=$root/prefix
failures=0
pass() { echo "PASS: $*"; }
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
finish() {
    if ((failures == 0)); then rm -rf "$root"; else echo "kept $root"; fi
}
trap finish EXIT

cmake --install "$build" --prefix "$prefix" >"$root/install.log" || { fail "cmake --install"; cat "$root/install.log"; exit 1; }
bin=$prefix/bin/cofsweep
share=$prefix/share

# ---------------------------------------------------------------- what landed where
for f in bin/cofsweep share/cofsweep/slurm/sweep.sbatch share/cofsweep/slurm/sweep-array.sbatch \
         share/cofsweep/slurm/merge.sbatch; do
    if [[ -x $prefix/$f ]]; then pass "$f installed, executable"; else fail "$f missing or not executable"; fi
done
for f in share/cofsweep/configs/quick-default.toml share/cofsweep/configs/cof-sweep.toml share/cofsweep/slurm/README.md \
         share/cofsweep/examples/tutorial-cell.toml share/doc/cofsweep/README.md share/doc/cofsweep/tutorial.md share/doc/cofsweep/formats.md share/doc/cofsweep/reliability.md \
         share/doc/cofsweep/img/validation-mu0.2-v0.1.svg share/man/man1/cofsweep.1 \
         share/bash-completion/completions/cofsweep; do
    if [[ -s $prefix/$f ]]; then pass "$f installed"; else fail "$f missing"; fi
done
shipped=$(find "$(dirname "$0")/../../configs" -name '*.toml' | wc -l)
installed=$(find "$share/cofsweep/configs" -name '*.toml' | wc -l)
((shipped == installed)) && pass "all $shipped configs installed" || fail "$installed of $shipped configs installed"

commands=$("$bin" --help | awk '/^Subcommands:/ { on = 1; next } on && /^  [a-z]/ { print $1 }')
(($(wc -w <<<"$commands") >= 11)) || fail "cofsweep --help lists only: $commands"

# ---------------------------------------------------------------- bash completion
completion=$share/bash-completion/completions/cofsweep
spec=$(bash -c "source '$completion' && complete -p cofsweep" 2>&1) || true
[[ $spec == "complete -o filenames -F _cofsweep cofsweep" ]] && pass "completion: $spec" || fail "completion: complete -p gives '$spec'"
offered=$(bash -c "source '$completion'; COMP_WORDS=(cofsweep ''); COMP_CWORD=1; _cofsweep; echo \"\${COMPREPLY[*]}\"")
missing=""
for c in $commands; do [[ " $offered " == *" $c "* ]] || missing+=" $c"; done
[[ -z $missing ]] && pass "completion offers every subcommand ($(wc -w <<<"$commands"))" || fail "completion lacks:$missing"
for probe in "run --dr:--dry-run" "run --res:--resume" "summary --c:--csv" "export-mesh --ca:--case" "locus --j:--json"; do
    words=${probe%%:*} want=${probe#*:}
    got=$(bash -c "source '$completion'; COMP_WORDS=(cofsweep $words); COMP_CWORD=2; _cofsweep; echo \"\${COMPREPLY[*]}\"")
    [[ " $got " == *" $want "* ]] && pass "completion: cofsweep $words -> $want" || fail "completion: cofsweep $words gives '$got'"
done
got=$(PATH=$prefix/bin:$PATH bash -c "source '$completion'; COMP_WORDS=(cofsweep case --set mu_w); COMP_CWORD=3; _cofsweep; echo \"\${COMPREPLY[*]}\"")
[[ $got == "mu_wall=" ]] && pass "completion: --set completes config keys" || fail "completion: --set mu_w gives '$got'"

# ---------------------------------------------------------------- man page
page=$share/man/man1/cofsweep.1
if command -v man >/dev/null; then
    text=$(MANWIDTH=120 man -l "$page" 2>"$root/man.err")
    [[ -s $root/man.err ]] && fail "man -l warns: $(head -n 3 "$root/man.err")"
else
    text=$(cat "$page")
fi
missing=""
for c in $commands; do grep -q "cofsweep $c" <<<"$text" || missing+=" $c"; done
[[ -z $missing ]] && pass "man page documents every subcommand" || fail "man page lacks:$missing"
grep -q "Exit codes: 0 done" <<<"$text" && grep -q -- "--dry-run" <<<"$text" && pass "man page has the exit codes and the options" ||
    fail "man page lacks the exit codes or the options of run"

# ---------------------------------------------------------------- Debian package
if command -v cpack >/dev/null && command -v dpkg-deb >/dev/null; then
    if (cd "$root" && cpack -G DEB --config "$build/CPackConfig.cmake" -B "$root/deb" >"$root/cpack.log" 2>&1); then
        deb=$(ls "$root"/deb/*.deb)
        listing=$(dpkg-deb -c "$deb")
        missing=""
        for f in ./usr/bin/cofsweep ./usr/share/man/man1/cofsweep.1 ./usr/share/bash-completion/completions/cofsweep \
                 ./usr/share/cofsweep/slurm/sweep.sbatch ./usr/share/doc/cofsweep/README.md; do
            grep -q " $f\$" <<<"$listing" || missing+=" $f"
        done
        depends=$(dpkg-deb -f "$deb" Depends)
        [[ -z $missing && $depends == *libhdf5* && $depends == *openmpi-bin* ]] &&
            pass "$(basename "$deb"): the installed files, depends on $depends" ||
            fail "$(basename "$deb"): missing$missing; Depends: $depends"
    else
        fail "cpack -G DEB"
        tail -n 20 "$root/cpack.log"
    fi
fi

# ---------------------------------------------------------------- the installed binary runs
work=$root/elsewhere
mkdir -p "$work"
if ((EUID == 0)); then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
t=$SECONDS
if (cd "$work" && mpirun -n 3 --oversubscribe "$bin" run -q >"$root/run.out" 2>&1); then
    rows=$(cd "$work" && "$bin" summary --csv quick-default.h5 | tail -n +2)
    done=$(awk -F, '$2 == "done"' <<<"$rows" | wc -l)
    ((done == 8)) && pass "installed cofsweep ran the quick default from $work: 8 of 8 cases done in $((SECONDS - t)) s" ||
        fail "quick default: $done of 8 cases done"
else
    fail "mpirun -n 3 $bin run (quick default) failed"
    tail -n 20 "$root/run.out"
fi

if ((failures)); then
    echo "FAIL: $failures check(s) failed"
    exit 1
fi
echo "PASS: the installed cofsweep"
