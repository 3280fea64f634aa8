#!/usr/bin/env bash
# Make sure a libLLVM >= 17 exists for Mitsuba's fast CPU backend (drjit 1.5 aborts with LLVM 15).
# Installs Debian's libllvm19 when run as root; otherwise explains and carries on (scalar fallback).
set -u
have_llvm() {
  for v in 19 20 21 18 17; do
    for d in /usr/lib/x86_64-linux-gnu /usr/lib/aarch64-linux-gnu /usr/lib /usr/local/lib "/usr/lib/llvm-$v/lib"; do
      [ -e "$d/libLLVM-$v.so" ] || [ -e "$d/libLLVM.so.$v.1" ] || [ -e "$d/libLLVM-$v.so.1" ] && return 0
    done
  done
  return 1
}
if have_llvm; then
  exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "[setup] installing Debian's libllvm19 for Mitsuba's llvm backend"
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libllvm19) \
    || echo "[setup] WARNING: apt-get could not install libllvm19; rendering falls back to the slow scalar backend"
else
  echo "[setup] not root (or no apt-get): skipping libllvm19; install it yourself for fast CPU rendering" \
       "(sudo apt-get install libllvm19); until then Mitsuba falls back to the scalar backend"
fi
exit 0
