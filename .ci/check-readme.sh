#!/usr/bin/env bash
# Checks that the README and docs/ say what the repository does:
#  1. every repository path that README.md or docs/**/*.md names exists: words in
#     `code spans` and in ```sh blocks that start with a top-level folder of the
#     repository (`core/src/mesh.rs`, `data/`) or are a top-level file (`Cargo.toml`), and
#     the targets of Markdown links (relative to the page), with their #anchors checked
#     against the headings of the page they point to;
#  2. the README's ```sh blocks run: each block is one bash script (set -e), run in a
#     temporary copy of the repository with `soapfilm` (and `cargo run --release --`)
#     meaning the binary given, unless its first line is on the SKIP list below (with the
#     reason); a block must finish within 120 s;
#  3. every quoted help text matches the binary: a fenced block whose first line is
#     `$ soapfilm ... --help` (or `-h`) must hold exactly what that command prints
#     (trailing blanks on a line are ignored, since editors strip them).
# Prints one line per problem and exits non-zero if there is any.
#
# Usage: bash .ci/check-readme.sh path/to/release/soapfilm
set -euo pipefail
[ $# -eq 1 ] || { echo "usage: $0 path/to/soapfilm" >&2; exit 2; }
bin=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
[ -x "$bin" ] || { echo "check-readme: $1 is not an executable" >&2; exit 2; }
cd "$(dirname "$0")/.."

# README blocks that are not run here: first line (prefix) -> why.
declare -A SKIP=(
    ["cargo build --release"]="builds the binary this check is given (the CI step before this one)"
    ["cargo test --workspace --release"]="takes minutes; the CI step 'tests' runs it"
    ["cd firmware-example"]="needs qemu-system-arm and defmt-print; the CI step firmware-example/ci.sh runs these"
    ["cargo build --release -p soapfilm-ffi"]="ffi/check.sh (a CI step) builds the library and compiles and runs the README's C example"
)

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
problems=0
problem() { echo "check-readme: $*"; problems=$((problems + 1)); }

# --- 1. paths and anchors; the sh and help blocks are written out for 2. and 3.
mkdir -p "$tmp/blocks" "$tmp/help"
git ls-files -co --exclude-standard >"$tmp/files"
pages=(README.md)
while IFS= read -r page; do pages+=("$page"); done < <(find docs -name '*.md' | sort)
python3 - "$tmp" "${pages[@]}" <<'PY' || problems=$((problems + $?))
import os, re, sys

tmp, pages = sys.argv[1], sys.argv[2:]
files = [l for l in open(os.path.join(tmp, "files")).read().split("\n") if l and os.path.exists(l)]
open(os.path.join(tmp, "existing"), "w").write("".join(f + "\n" for f in files))
known = set(files)
for f in files:
    parts = f.split("/")
    for i in range(1, len(parts)):
        known.add("/".join(parts[:i]))
top = {f.split("/")[0] for f in files}

def slug(heading):
    s = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return s.replace(" ", "-")

def anchors(page):
    out, seen, fence = set(), {}, False
    for line in open(page):
        if line.startswith("```"):
            fence = not fence
        m = None if fence else re.match(r"^#{1,6} (.*?)\s*#*\s*$", line)
        if m:
            s = slug(m.group(1))
            n = seen.get(s, 0)
            seen[s] = n + 1
            out.add(s if n == 0 else f"{s}-{n}")
    return out

anchor_cache = {}
def has_anchor(page, anchor):
    if page not in anchor_cache:
        anchor_cache[page] = anchors(page)
    return anchor in anchor_cache[page]

bad = 0
def report(page, line, what):
    global bad
    bad += 1
    print(f"check-readme: {page}:{line}: {what}")

def check_word(page, n, word):
    word = word.strip("\"'()[]<>,;")
    word = re.sub(r":\d+(-\d+)?$", "", word)      # path:line
    word = word.rstrip(":.")
    if not re.fullmatch(r"\.?[A-Za-z0-9_][A-Za-z0-9_.+/#-]*", word):
        return
    path, _, anchor = word.partition("#")
    first = path.split("/")[0]
    if not (first in top and ("/" in path or path in known)):
        return
    if path.rstrip("/") not in known:
        report(page, n, f"missing path {path}")
    elif anchor and path.endswith(".md") and not has_anchor(path, anchor):
        report(page, n, f"missing anchor {path}#{anchor}")

nblock = 0
for page in pages:
    lines = open(page).read().split("\n")
    base = os.path.dirname(page)
    i = 0
    while i < len(lines):
        line, n = lines[i], i + 1
        if line.startswith("```"):
            info = line[3:].strip()
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            body = lines[i + 1 : j]
            if info == "sh":
                for k, b in enumerate(body):
                    for w in b.split():
                        check_word(page, n + 1 + k, w)
                if page == "README.md":
                    nblock += 1
                    with open(os.path.join(tmp, "blocks", f"{nblock:03}.sh"), "w") as f:
                        f.write(f"{page}\n{n + 1}\n" + "\n".join(body) + "\n")
            m = re.fullmatch(r"\$ (soapfilm( [^`]*)? (--help|-h))", body[0]) if body else None
            if m:
                nblock += 1
                with open(os.path.join(tmp, "help", f"{nblock:03}.cmd"), "w") as f:
                    f.write(f"{page}:{n + 1}\n{m.group(1)}\n")
                with open(os.path.join(tmp, "help", f"{nblock:03}.expected"), "w") as f:
                    f.write("\n".join(x.rstrip() for x in body[1:]).rstrip("\n") + "\n")
            i = j + 1
            continue
        spans = re.findall(r"`([^`]+)`", line)
        for s in spans:
            for w in s.split():
                check_word(page, n, w)
        text = re.sub(r"`[^`]+`", "", line)
        for target in re.findall(r"\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)", text):
            if re.match(r"^[a-z]+:", target):
                continue
            path, _, anchor = target.partition("#")
            full = os.path.normpath(os.path.join(base, path)) if path else page
            if path and full not in known:
                report(page, n, f"missing link target {target}")
            elif anchor and full.endswith(".md") and not has_anchor(full, anchor):
                report(page, n, f"missing anchor {target}")
        i += 1
sys.exit(min(bad, 100))
PY

# --- 2. the README's shell blocks, in a temporary copy of the repository
work="$tmp/repo"
mkdir -p "$work/.check-bin"
tar -cf - -T "$tmp/existing" | tar -xf - -C "$work"
ln -s "$bin" "$work/.check-bin/soapfilm"
declare -A used=()
for block in "$tmp"/blocks/*.sh; do
    [ -e "$block" ] || continue
    page=$(sed -n 1p "$block")
    start=$(sed -n 2p "$block")
    first=$(sed -n 3p "$block")
    skipped=""
    for prefix in "${!SKIP[@]}"; do
        if { [ "$first" = "$prefix" ] || [[ "$first" == "$prefix "* ]]; } &&
            [ ${#prefix} -gt ${#skipped} ]; then
            skipped=$prefix # the longest prefix that matches
        fi
    done
    if [ -n "$skipped" ]; then
        used[$skipped]=1
        echo "check-readme: $page:$start: not run: $first (${SKIP[$skipped]})"
        continue
    fi
    {
        echo 'set -eo pipefail'
        echo "trap 'echo \"check-readme: $page:\$((LINENO + $start - 5)): command failed (status \$?): \$BASH_COMMAND\" >&2' ERR"
        echo 'cargo() { if [ "${1-}" = run ] && [ "${2-}" = --release ] && [ "${3-}" = -- ]; then shift 3; soapfilm "$@"; else echo "check-readme: cargo $* is not run here: add it to the SKIP list" >&2; return 97; fi; }'
        echo 'export PATH="$PWD/.check-bin:$PATH"'
        tail -n +3 "$block"
    } >"$block.run"
    echo "check-readme: $page:$start: running: $first"
    status=0
    (cd "$work" && timeout 120 bash "$block.run") >"$block.log" 2>&1 || status=$?
    if [ "$status" -ne 0 ]; then
        grep '^check-readme: ' "$block.log" || true
        [ "$status" -eq 124 ] && echo "check-readme: $page:$start: timed out after 120 s"
        problem "$page:$start: the block starting '$first' failed (status $status); its last output:"
        grep -v '^check-readme: ' "$block.log" | tail -n 15 | sed 's/^/    /'
    fi
done
for prefix in "${!SKIP[@]}"; do
    [ -n "${used[$prefix]-}" ] || problem "the SKIP entry '$prefix' matches no README block: remove it"
done

# --- 3. quoted help texts
for cmd in "$tmp"/help/*.cmd; do
    [ -e "$cmd" ] || continue
    where=$(sed -n 1p "$cmd")
    line=$(sed -n 2p "$cmd")
    read -r -a args <<<"${line#soapfilm}"
    actual="${cmd%.cmd}.actual"
    if ! "$bin" "${args[@]}" 2>&1 | sed 's/[[:space:]]*$//' >"$actual"; then
        problem "$where: '$line' failed"
        continue
    fi
    if diff -u --label "$where (quoted)" --label "$line (actual)" "${cmd%.cmd}.expected" "$actual" \
        >"$actual.diff"; then
        echo "check-readme: $where: '$line' matches"
    else
        problem "$where: the quoted '$line' differs from the binary's:"
        cat "$actual.diff"
    fi
done

if [ "$problems" -ne 0 ]; then
    echo "check-readme: FAILED ($problems problems)"
    exit 1
fi
echo "check-readme: README.md and docs/ paths, commands and help texts are current"
