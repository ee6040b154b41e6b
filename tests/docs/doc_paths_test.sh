#!/usr/bin/env bash
# Every path a document names exists: each `dir/file.ext` written in backticks
# in the documents given (relative to the source tree) must be a file or folder
# of the tree. Usage: doc_paths_test.sh SOURCE_DIR DOC...
set -euo pipefail
src=$1
shift
missing=0
for doc in "$@"; do
  [ -f "$src/$doc" ] || { echo "$doc: no such document" >&2; exit 1; }
  # Backticked words with a slash and a file ending (or a trailing slash).
  while IFS= read -r path; do
    if [ ! -e "$src/$path" ]; then
      echo "$doc names $path, which does not exist" >&2
      missing=$((missing + 1))
    fi
  done < <(grep -o '`[A-Za-z0-9_.-]*/[A-Za-z0-9_./-]*`' "$src/$doc" | tr -d '`' |
           grep -E '(\.[a-z]+|/)$' | sort -u)
done
if [ "$missing" -gt 0 ]; then
  echo "$missing missing path(s)" >&2
  exit 1
fi
echo "every named path exists"
