#!/usr/bin/env bash
# A throw-away test PKI with openssl: a CA, a server certificate for
# localhost / 127.0.0.1, and client certificates, for TLS, mTLS and DDS
# Security tests. Not for production.
#   scripts/make-test-pki.sh DIR
set -euo pipefail
dir="${1:?usage: make-test-pki.sh DIR}"
mkdir -p "$dir"
cd "$dir"
subj() { echo "/C=XX/O=capture test/CN=$1"; }
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 30 -subj "$(subj capture-test-ca)" \
  -keyout ca.key -out ca.pem 2>/dev/null
issue() {  # name, extensions
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -subj "$(subj "$1")" -keyout "$1.key" -out "$1.csr" 2>/dev/null
  printf '%s\n' "$2" > "$1.ext"
  openssl x509 -req -in "$1.csr" -CA ca.pem -CAkey ca.key -CAcreateserial -days 30 -extfile "$1.ext" -out "$1.pem" 2>/dev/null
  rm -f "$1.csr" "$1.ext"
}
issue server "subjectAltName=DNS:localhost,IP:127.0.0.1
extendedKeyUsage=serverAuth"
issue client "extendedKeyUsage=clientAuth"
issue reader "extendedKeyUsage=clientAuth"
echo "test PKI in $dir: ca.pem, server.{pem,key}, client.{pem,key}, reader.{pem,key}"
