#!/usr/bin/env bash
# Fetches the CMU motion capture that training, evaluation and the tests read into DEST/cmu, from
# the public repositories deploy/data/cmu/sources.tsv names (file, repository, commit, path,
# bytes, sha256; the same rows as ../shared/data/cmu/sources.tsv). Then MOTION_DATA_DIR=DEST.
#
#   deploy/fetch-data.sh DEST
#   MOTION_DATA_MIRROR=file:///srv/mirror deploy/fetch-data.sh DEST   # MIRROR/REPO/COMMIT/PATH
#
# Safe to re-run: files already present with the right sha256 are kept, a part file an
# interrupted run left is resumed, and a file is moved to its name only once its sha256 matches.
# A file whose sha256 does not match is refused (exit 1). index.tsv, which makes DEST a data
# root, is written last and only when every file checks out.
set -euo pipefail
manifest="$(cd "$(dirname "$0")" && pwd)/data/cmu"
if [ $# -ne 1 ]; then
  echo "usage: $0 DEST   (fetches into DEST/cmu; then MOTION_DATA_DIR=DEST)" >&2
  exit 2
fi
dest="$1/cmu"
base="${MOTION_DATA_MIRROR:-https://raw.githubusercontent.com}"
mkdir -p "$dest"
rm -f "$dest/index.tsv"  # DEST is not a data root until every file has been checked

sha_of() { sha256sum < "$1" | cut -d' ' -f1; }
size_of() { stat -c %s "$1" 2>/dev/null || echo 0; }
# On $file's row: continue (or start) $part from $url; it is checked afterwards.
download() {
  if [ "$(size_of "$part")" -lt "$bytes" ]; then
    curl -fsSL --retry 3 -C - -o "$part" "$url" ||
      echo "fetch-data: $file: download from $url failed (curl exit $?)" >&2
  fi
}
verified() { [ -f "$part" ] && [ "$(sha_of "$part")" = "$sha" ]; }

kept=0 fetched=0 failed=0
while IFS=$'\t' read -r file repo commit path bytes sha; do
  case "$file" in
    /* | *..*) echo "fetch-data: manifest row '$file' is not a relative path" >&2; exit 1 ;;
  esac
  target="$dest/$file" part="$dest/$file.part" url="$base/$repo/$commit/$path"
  if [ -f "$target" ] && [ "$(sha_of "$target")" = "$sha" ]; then
    kept=$((kept + 1))
    continue
  fi
  rm -f "$target"  # absent, or changed since it was checked
  mkdir -p "$(dirname "$target")"
  have=$(size_of "$part")
  [ "$have" -gt 0 ] && echo "fetch-data: $file: resuming after $have bytes" >&2
  download
  if ! verified && [ "$have" -gt 0 ]; then
    echo "fetch-data: $file: the part file was not a prefix of it; downloading it again" >&2
    rm -f "$part"
    download
  fi
  if verified; then
    mv "$part" "$target"
    fetched=$((fetched + 1))
  else
    [ -f "$part" ] &&
      echo "fetch-data: $file: sha256 $(sha_of "$part") does not match the manifest's $sha" \
        "($url); refused" >&2
    rm -f "$part"
    failed=$((failed + 1))
  fi
done < <(tail -n +2 "$manifest/sources.tsv")

if [ "$failed" -gt 0 ]; then
  echo "fetch-data: $failed files failed ($fetched fetched, $kept already present);" \
    "$dest has no index.tsv" >&2
  exit 1
fi
cp "$manifest/sources.tsv" "$manifest/LICENSE-CMU.txt" "$dest/"
cp "$manifest/index.tsv" "$dest/index.tsv.tmp" && mv "$dest/index.tsv.tmp" "$dest/index.tsv"
echo "fetch-data: $dest complete: $fetched fetched, $kept already present; export MOTION_DATA_DIR=$1"
