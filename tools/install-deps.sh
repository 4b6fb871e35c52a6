#!/bin/bash
# Installs the Debian 12 packages fgmcal needs (only the missing ones). Run as root.
set -euo pipefail
PKGS=(g++ cmake ninja-build pkg-config git
      libeigen3-dev libcli11-dev libtomlplusplus-dev
      libzmq3-dev cppzmq-dev libprotobuf-dev protobuf-compiler libspdlog-dev libfmt-dev
      libsystemd-dev dpkg-dev systemd
      libgtest-dev libgmock-dev libbenchmark-dev
      clang libclang-rt-14-dev
      python3 python3-numpy python3-zmq python3-protobuf python3-matplotlib python3-yaml
      prometheus
      libsqlite3-dev libcpp-httplib-dev libssl-dev zlib1g-dev libbrotli-dev libjs-dygraphs chromium
      libjcdf-java default-jre-headless
      slurmctld slurmd slurm-client munge)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "install-deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install-deps: all packages present"
fi
