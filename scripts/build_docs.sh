#!/usr/bin/env sh
# The user documentation: regenerate the reference pages from flexarm's own tables
# (docs/gen_reference.py), then build the site with MkDocs in strict mode, so that any warning
# (a broken link or anchor, a page missing from the nav) fails the build.
#   sh scripts/build_docs.sh [SITE_DIR]      default: a temporary folder, removed afterwards
set -eu
cd "$(dirname "$0")/.."
if ! python3 -c "import mkdocs" >/dev/null 2>&1; then
    python3 -m pip install --quiet mkdocs
fi
python3 docs/gen_reference.py
if [ "$#" -ge 1 ]; then
    site="$1"
    keep=1
else
    site="$(mktemp -d "${TMPDIR:-/tmp}/flexarm-site.XXXXXX")"
    keep=0
fi
status=0
# (not --quiet: it hides the warnings from the strict-mode count, and the build passes)
python3 -m mkdocs build --strict --config-file mkdocs.yml --site-dir "$site" || status=$?
if [ "$keep" = 0 ]; then
    rm -rf "$site"
else
    [ "$status" = 0 ] && echo "site built in $site"
fi
exit "$status"
