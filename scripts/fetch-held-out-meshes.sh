#!/usr/bin/env bash
# The held-out object meshes of `riga benchmark --suite shapes --shape-set held-out`: CGAL 5.5.1's
# data/meshes, from Debian's libcgal-demo package (fetched with apt-get download, not installed;
# the meshes keep their own licences and stay out of the repository). Extracts them into
# data/held-out-meshes/cgal (git-ignored), or into $1.
set -euo pipefail
cd "$(dirname "$0")/.."
dest=${1:-data/held-out-meshes/cgal}
if [ -f "$dest/armadillo.off" ]; then echo "$dest: already there"; exit 0; fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
command -v apt-get >/dev/null || { echo "needs apt-get (Debian) to fetch libcgal-demo" >&2; exit 2; }
SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
if ! apt-cache show libcgal-demo >/dev/null 2>&1; then $SUDO apt-get update -qq; fi
(cd "$tmp" && apt-get download -qq libcgal-demo 2>/dev/null) || { echo "apt-get download libcgal-demo failed" >&2; exit 2; }
dpkg-deb -x "$tmp"/libcgal-demo_*.deb "$tmp/x"
mkdir -p "$tmp/d" "$dest"
tar xzf "$tmp/x/usr/share/doc/libcgal-dev/data.tar.gz" -C "$tmp/d" data/meshes
cp "$tmp"/d/data/meshes/* "$dest"/
echo "$(ls "$dest" | wc -l) files in $dest"
