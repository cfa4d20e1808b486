#!/usr/bin/env bash
# Installs the Debian packages that the test suite uses as real peers: mosquitto (MQTT broker,
# with mosquitto_passwd), iverilog (simulates the exported Verilog filters), chromium (drives the
# live dashboard) and openssl (makes the certificate of the TLS broker in the MQTT tests).
# Skips what is already there; needs root (or sudo) only when something is missing.
set -euo pipefail
need=()
command -v mosquitto >/dev/null 2>&1 || [ -x /usr/sbin/mosquitto ] || need+=(mosquitto)
command -v iverilog >/dev/null 2>&1 || need+=(iverilog)
command -v chromium >/dev/null 2>&1 || need+=(chromium)
command -v openssl >/dev/null 2>&1 || need+=(openssl)
[ ${#need[@]} -eq 0 ] && exit 0
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
echo "installing Debian packages: ${need[*]}" >&2
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}" >/dev/null
