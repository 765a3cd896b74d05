#!/bin/sh
# Make sure the system libraries cappa needs are there: Python's venv and Mesa's EGL.
# Installs them with apt-get where we can (root, or sudo); otherwise stops with the one-line fix.
set -eu
missing=""
for pkg in "$@" python3-venv; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "ok installed" || missing="$missing $pkg"
done
# A python3 that is not Debian's (pyenv, conda) brings its own venv.
if python3 -c "import venv, ensurepip" 2>/dev/null; then
    missing=$(echo "$missing" | sed 's/ python3-venv//')
fi
[ -z "$missing" ] && exit 0
if ! command -v apt-get >/dev/null 2>&1; then
    echo "cappa needs:$missing (Mesa's EGL and OpenGL drivers); install them with your package manager" >&2
    exit 1
fi
if [ "$(id -u)" = 0 ]; then SUDO=""; elif command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "cappa needs:$missing — run: sudo apt-get install -y$missing" >&2
    exit 1
fi
echo "installing$missing" >&2
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq $missing >/dev/null
