#!/bin/bash
# Writes the man page of cofsweep (troff, section 1) from the program's own help: the
# top-level --help and every subcommand's --help, so that the page says what the
# installed program does. Run by the build (src/app/CMakeLists.txt).
#
#   bash scripts/make-manpage.sh COFSWEEP_BINARY OUTPUT.1
set -euo pipefail
bin=$1
out=$2

# Help text as troff: backslashes escaped, a leading . or ' (a troff request) guarded,
# the layout kept (no filling, no hyphenation).
troff() { sed -e 's/\\/\\e/g' -e "s/^\([.']\)/\\\\\&\1/" -e 's/^-/\\-/'; }

# The subcommand names: the first word of each entry under "Subcommands:".
commands() { awk '/^Subcommands:/ { on = 1; next } on && /^  [a-z]/ { print $1 }' <<<"$1"; }

top=$("$bin" --help)
version=$("$bin" --version)
summary=$(head -n 1 <<<"$top" | sed -e 's/^cofsweep: //' -e 's/,$//')
# The page's date: of the source (SOURCE_DATE_EPOCH, for reproducible packages), else today.
date=$(date -u -d "@${SOURCE_DATE_EPOCH:-$(date +%s)}" +%Y-%m-%d)

tmp=$out.tmp
{
    echo ".TH COFSWEEP 1 \"$date\" \"$version\" \"User Commands\""
    echo ".SH NAME"
    echo "cofsweep \\- $summary"
    echo ".SH SYNOPSIS"
    echo ".B cofsweep"
    echo "\\fICOMMAND\\fR [\\fIOPTIONS\\fR] [\\fIARGUMENTS\\fR]"
    echo ".br"
    echo ".B mpirun"
    echo "\\-n \\fIN\\fR"
    echo ".B cofsweep run"
    echo "[\\fISWEEP.toml\\fR] [\\fIOPTIONS\\fR]"
    echo ".SH DESCRIPTION"
    echo ".nf"
    echo ".nh"
    troff <<<"$top"
    echo ".fi"
    echo ".SH COMMANDS"
    for c in $(commands "$top"); do
        echo ".SS \"cofsweep $c\""
        echo ".nf"
        "$bin" "$c" --help | troff
        echo ".fi"
    done
    echo ".SH FILES"
    echo ".TP"
    echo ".I share/cofsweep/configs/"
    echo "ready sweeps and cases (quick-default.toml is the built-in default of cofsweep run)"
    echo ".TP"
    echo ".I share/cofsweep/slurm/"
    echo "batch scripts for Slurm: one sweep, a job array and its merge"
    echo ".TP"
    echo ".I share/doc/cofsweep/"
    echo "README.md and the documents: formats.md (the archive), reliability.md, physics.md, ..."
    echo ".SH SEE ALSO"
    echo ".BR mpirun (1),"
    echo ".BR h5dump (1)"
} >"$tmp"
mv "$tmp" "$out"
