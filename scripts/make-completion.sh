#!/bin/bash
# Writes the bash completion of cofsweep from the program's own help: the subcommands
# of the top-level --help, and each subcommand's options from its --help (an option
# followed by a value type, e.g. "-o,--output TEXT", takes a value). Run by the build
# (src/app/CMakeLists.txt); installed as share/bash-completion/completions/cofsweep.
#
#   bash scripts/make-completion.sh COFSWEEP_BINARY OUTPUT
set -euo pipefail
bin=$1
out=$2

top=$("$bin" --help)
commands=$(awk '/^Subcommands:/ { on = 1; next } on && /^  [a-z]/ { print $1 }' <<<"$top" | tr '\n' ' ')

# "NAMES VALUE?" per option of a help text: all names of the option, and 1 if it takes a value.
options() {
    awk '/^Options:/ { on = 1; next } on && /^$/ { on = 0 }
         on && /^  -/ { n = split($1, names, ","); takes = ($2 != "" && $2 !~ /^[A-Z][a-z]/ && $2 ~ /^[A-Z]/) ? 1 : 0
                        for (i = 1; i <= n; i++) printf "%s%s", names[i], (i < n ? " " : "")
                        print "|" takes }' <<<"$1"
}

tmp=$out.tmp
{
    echo "# bash completion for cofsweep; generated from its --help by scripts/make-completion.sh"
    echo "_cofsweep() {"
    echo "    local cur=\${COMP_WORDS[COMP_CWORD]} prev=\${COMP_WORDS[COMP_CWORD-1]}"
    echo "    if ((COMP_CWORD == 1)); then"
    echo "        COMPREPLY=(\$(compgen -W \"$commands-h --help -V --version\" -- \"\$cur\"))"
    echo "        return"
    echo "    fi"
    echo "    local flags='' valued=''"
    echo "    case \${COMP_WORDS[1]} in"
    for c in $commands; do
        flags="" valued=""
        while IFS='|' read -r names takes; do
            [[ -z "$names" ]] && continue
            if [[ $takes == 1 ]]; then valued+="$names "; else flags+="$names "; fi
        done < <(options "$("$bin" "$c" --help)")
        echo "        $c) flags='$flags' valued='$valued' ;;"
    done
    echo "        *) return ;;"
    echo "    esac"
    echo "    if [[ \" \$valued \" == *\" \$prev \"* ]]; then"
    echo "        if [[ \$prev == --set ]]; then  # the config keys, by full name and short name"
    echo "            local keys"
    echo "            keys=\$(\"\${COMP_WORDS[0]}\" params 2>/dev/null | sed -n 's/^\\([a-z][a-z_.0-9]*\\)\\( (\\([a-z_0-9]*\\))\\)\\{0,1\\}\$/\\1 \\3/p')"
    echo "            COMPREPLY=(\$(compgen -S = -W \"\$keys\" -- \"\$cur\"))"
    echo "            compopt -o nospace 2>/dev/null"
    echo "        else"
    echo "            COMPREPLY=(\$(compgen -f -- \"\$cur\"))"
    echo "        fi"
    echo "        return"
    echo "    fi"
    echo "    if [[ \$cur == -* ]]; then"
    echo "        COMPREPLY=(\$(compgen -W \"\$flags \$valued\" -- \"\$cur\"))"
    echo "    else"
    echo "        COMPREPLY=(\$(compgen -f -- \"\$cur\"))"
    echo "    fi"
    echo "}"
    echo "complete -o filenames -F _cofsweep cofsweep"
} >"$tmp"
mv "$tmp" "$out"
