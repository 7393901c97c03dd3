#!/usr/bin/env bash
# Make sure Debian's Chromium is there for the browser tests (the viewer, the run pages).
# Installs Debian's chromium package when it is missing and we may (root + apt-get);
# otherwise says exactly what to install. The tests skip, naming the package, without it.
set -u
if command -v chromium >/dev/null 2>&1; then
  exit 0
fi
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "ensure-chromium: no chromium; installing Debian's package chromium"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq && apt-get install -y -qq chromium >/dev/null
fi
if command -v chromium >/dev/null 2>&1; then
  exit 0
fi
echo "ensure-chromium: Debian's chromium is not installed; the browser tests will be skipped." >&2
echo "ensure-chromium: install it with 'sudo apt-get install chromium', then retry." >&2
exit 0
