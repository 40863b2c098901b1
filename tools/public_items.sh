#!/usr/bin/env bash
# Counts the library's public surface from its rustdoc output: one item page per public item
# path (struct, enum, trait, function, constant, type alias, module), and the documented fields
# of public structs and enum variants. Run from the repository root; builds the docs first.
# Usage: tools/public_items.sh [cargo doc arguments]
set -euo pipefail
cargo doc --locked --no-deps --lib "$@" >/dev/null 2>&1
doc=target/doc/ibvs
items=$(find "$doc" -name '*.html' | grep -E '/(struct|enum|trait|fn|constant|type|static|macro)\.[^/]+\.html$' | wc -l)
modules=$(find "$doc" -name index.html | wc -l)
fields=$(find "$doc" -name 'struct.*.html' -o -name 'enum.*.html' | xargs cat | grep -o 'id="\(structfield\|variant\)\.[A-Za-z0-9_]*\.field\.[A-Za-z0-9_]*"\|id="structfield\.[A-Za-z0-9_]*"' | wc -l)
echo "public items: $items (in $modules modules), public fields: $fields"
