#!/usr/bin/env bash
# cmake and a C++ compiler build arm_interfaces (ament_cmake + rosidl). Install them with apt-get
# when missing and we are root; otherwise say what to install. Writes nothing else on the machine.
set -euo pipefail
missing=()
command -v cmake >/dev/null 2>&1 || missing+=(cmake)
command -v g++ >/dev/null 2>&1 || missing+=(g++)
command -v make >/dev/null 2>&1 || missing+=(make)
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "ensure_build_tools: installing ${missing[*]} with apt-get"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"
else
  echo "ensure_build_tools: ${missing[*]} not found; install them (Debian: sudo apt-get install cmake g++ make)" >&2
  exit 1
fi
