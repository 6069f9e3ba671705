#!/usr/bin/env bash
# Formats the C++ sources with clang-format and the repository's .clang-format.
#   scripts/format.sh            rewrite every tracked .h/.cpp in place
#   scripts/format.sh --check    list the files that would change; exit 1 if any
#   scripts/format.sh FILE...    format only these files
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
clang_format="${CLANG_FORMAT:-clang-format}"
command -v "$clang_format" >/dev/null || { echo "format.sh: error: $clang_format not found (apt-get install clang-format)" >&2; exit 2; }
check=0
if [ "${1:-}" = "--check" ]; then check=1; shift; fi
if [ $# -gt 0 ]; then files=("$@"); else mapfile -t files < <(git ls-files '*.h' '*.cpp'); fi
changed=0
for f in "${files[@]}"; do
  if [ "$check" -eq 1 ]; then
    if ! "$clang_format" "$f" | cmp -s - "$f"; then echo "$f"; changed=1; fi
  else
    "$clang_format" -i "$f"
  fi
done
exit "$changed"
