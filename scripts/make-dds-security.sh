#!/usr/bin/env bash
# DDS Security for the live stream, for tests and a first deployment: a test
# PKI, the signed governance and permissions documents, and one Cyclone
# config per identity (server, reader), plus a `rogue` identity from another
# CA that must receive nothing.
#   scripts/make-dds-security.sh DIR
set -euo pipefail
src="$(cd "$(dirname "$0")/.." && pwd)/deploy/dds-security"
dir="$(mkdir -p "${1:?usage: make-dds-security.sh DIR}" && cd "$1" && pwd)"
"$(dirname "$0")/make-test-pki.sh" "$dir" >/dev/null
dn() { openssl x509 -in "$dir/$1.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//'; }
sed -e "s|@SERVER_DN@|$(dn server)|" -e "s|@READER_DN@|$(dn reader)|" "$src/permissions.xml.in" > "$dir/permissions.xml"
cp "$src/governance.xml" "$dir/governance.xml"
for doc in governance permissions; do
  openssl smime -sign -in "$dir/$doc.xml" -text -out "$dir/$doc.p7s" -signer "$dir/ca.pem" -inkey "$dir/ca.key" -outform SMIME
done
# The rogue: its own CA, its own signed documents, a valid-looking config.
( cd "$dir" && mkdir -p rogue && cd rogue &&
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 30 -subj "/C=XX/O=rogue/CN=rogue-ca" \
    -keyout rogue-ca.key -out rogue-ca.pem 2>/dev/null &&
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -subj "/C=XX/O=rogue/CN=rogue" -keyout rogue.key -out rogue.csr 2>/dev/null &&
  openssl x509 -req -in rogue.csr -CA rogue-ca.pem -CAkey rogue-ca.key -CAcreateserial -days 30 -out rogue.pem 2>/dev/null &&
  sed -e "s|@SERVER_DN@|CN=rogue,O=rogue,C=XX|" -e "s|@READER_DN@|CN=rogue,O=rogue,C=XX|" "$src/permissions.xml.in" > permissions.xml &&
  cp "$src/governance.xml" governance.xml &&
  for doc in governance permissions; do
    openssl smime -sign -in $doc.xml -text -out $doc.p7s -signer rogue-ca.pem -inkey rogue-ca.key -outform SMIME
  done )
conf() {  # who, ca, file prefix, dir
  sed -e "s|@DIR@|$4|g" -e "s|@CA@|$2|g" -e "s|@WHO@|$1|g" -e "s|@PREFIX@|$3|g" "$src/config.xml.in" > "$dir/cyclonedds-$1.xml"
}
conf server ca "" "$dir"
conf reader ca "" "$dir"
conf rogue rogue-ca "" "$dir/rogue"
echo "DDS Security in $dir: cyclonedds-server.xml, cyclonedds-reader.xml, cyclonedds-rogue.xml"
