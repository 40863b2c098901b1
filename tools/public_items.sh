#!/usr/bin/env bash
# Counts the library's public surface from its rustdoc output: one page per public item
# (struct, enum, trait, function, constant, type alias, static, macro), not counting the redirect
# pages rustdoc leaves where a private module's item is re-exported, and the documented fields of
# public structs and of enum variants. Run from the repository root; builds the docs first.
# Usage: tools/public_items.sh [cargo doc arguments]
set -euo pipefail
cargo doc --locked --no-deps --lib "$@" >/dev/null 2>&1
python3 - <<'PY'
import os, re
items = fields = modules = 0
for d, _, fs in os.walk("target/doc/ibvs"):
    for f in fs:
        text = open(os.path.join(d, f), errors="replace").read()
        if 'http-equiv="refresh"' in text:
            continue
        if f == "index.html":
            modules += 1
        elif re.match(r"(struct|enum|trait|fn|constant|type|static|macro)\.", f):
            items += 1
            if f.startswith(("struct.", "enum.")):
                fields += len(set(re.findall(r'id="((?:structfield|variant)\.[A-Za-z0-9_.]*field\.[A-Za-z0-9_]+|structfield\.[A-Za-z0-9_]+)"', text)))
print(f"public items: {items} (in {modules} modules), public fields: {fields}")
PY
