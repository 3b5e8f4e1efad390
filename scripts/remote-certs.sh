#!/usr/bin/env bash
# Certificates for the remote bridge's mutual TLS ([remote] control = true), made with openssl:
# a certificate authority, the bridge's certificate (for the host names and addresses given, and
# localhost/127.0.0.1), and one operator's client certificate.
#   scripts/remote-certs.sh DIR [HOST_OR_IP ...]
# Writes DIR/ca.pem (give it to every client: --tls-ca), DIR/ca-key.pem (keep it off the vessel's
# network), DIR/bridge.pem + bridge-key.pem ([remote.tls] cert, key) and DIR/operator.pem +
# operator-key.pem (ahc ctl --remote ... --tls-cert, --tls-key). A site with its own PKI uses its
# own files instead. Keys are ECDSA P-256; the certificates are valid for 825 days.
set -euo pipefail
DIR="${1:?usage: remote-certs.sh DIR [HOST_OR_IP ...]}"
shift
mkdir -p "$DIR"
cd "$DIR"
umask 077
SAN="DNS:localhost,IP:127.0.0.1"
for h in "$@"; do
  if [[ "$h" =~ ^[0-9.]+$ || "$h" == *:* ]]; then SAN="$SAN,IP:$h"; else SAN="$SAN,DNS:$h"; fi
done
key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }

key ca-key.pem
openssl req -x509 -new -key ca-key.pem -days 825 -subj "/CN=AHC winch CA" \
  -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
  -out ca.pem

sign() { # name subject extensions
  key "$1-key.pem"
  openssl req -new -key "$1-key.pem" -subj "$2" -out "$1.csr"
  printf '%s\n' "$3" > "$1.ext"
  openssl x509 -req -in "$1.csr" -CA ca.pem -CAkey ca-key.pem -CAcreateserial -days 825 \
    -extfile "$1.ext" -out "$1.pem" 2>/dev/null
  rm -f "$1.csr" "$1.ext"
}
sign bridge "/CN=ahc remote bridge" "basicConstraints=CA:FALSE
keyUsage=critical,digitalSignature
extendedKeyUsage=serverAuth
subjectAltName=$SAN"
sign operator "/CN=ahc operator" "basicConstraints=CA:FALSE
keyUsage=critical,digitalSignature
extendedKeyUsage=clientAuth"
rm -f ca.srl
chmod 644 ca.pem bridge.pem operator.pem
echo "wrote $(pwd)/{ca,bridge,operator}.pem and their keys (bridge for $SAN)"
