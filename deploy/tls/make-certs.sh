#!/usr/bin/env bash
# A private CA and one certificate per host or process, for Zenoh mutual TLS on a LAN.
#
#   deploy/tls/make-certs.sh OUT_DIR NAME[=HOST[,HOST...]] ...
#   deploy/tls/make-certs.sh certs env=10.0.0.5,envhost robot-0 robot-1 robot-2 monitor vision
#
# Each NAME becomes a certificate whose common name is NAME (the access-control rules of
# `sqkf security config env` match robots by it: robot-<id>), valid for client and server
# use, with subjectAltNames localhost, 127.0.0.1 and the HOSTs given (IPs or DNS names).
# The CA key stays in OUT_DIR/ca.key: keep it off the robots. Re-running keeps the CA and
# re-issues the named certificates. Keys are EC P-256, PKCS#8, readable by their owner only.
set -euo pipefail

if [[ $# -lt 2 ]]; then
  echo "usage: $0 OUT_DIR NAME[=HOST[,HOST...]] ..." >&2
  exit 2
fi
out=$1
shift
mkdir -p "$out"
umask 077
days=${SQKF_CERT_DAYS:-825}

if [[ ! -f "$out/ca.pem" ]]; then
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -days 3650 \
    -subj "/CN=sqkf-ca" -addext "basicConstraints=critical,CA:TRUE" \
    -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -keyout "$out/ca.key" -out "$out/ca.pem" 2>/dev/null
fi

for spec in "$@"; do
  name=${spec%%=*}
  hosts=""
  [[ "$spec" == *=* ]] && hosts=${spec#*=}
  if [[ ! "$name" =~ ^[A-Za-z0-9][A-Za-z0-9._-]*$ ]]; then
    echo "$0: $name: a name is letters, digits, '.', '_' and '-'" >&2
    exit 2
  fi
  san="DNS:localhost,IP:127.0.0.1"
  IFS=',' read -ra extra <<< "$hosts"
  for h in "${extra[@]}"; do
    [[ -z "$h" ]] && continue
    if [[ "$h" =~ ^[0-9.]+$ || "$h" == *:* ]]; then san="$san,IP:$h"; else san="$san,DNS:$h"; fi
  done
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -subj "/CN=$name" \
    -keyout "$out/$name.key" -out "$out/$name.csr" 2>/dev/null
  ext=$(mktemp)
  printf 'basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature\nextendedKeyUsage=serverAuth,clientAuth\nsubjectAltName=%s\n' \
    "$san" > "$ext"
  openssl x509 -req -in "$out/$name.csr" -CA "$out/ca.pem" -CAkey "$out/ca.key" -CAcreateserial \
    -days "$days" -extfile "$ext" -out "$out/$name.pem" 2>/dev/null
  rm -f "$ext" "$out/$name.csr"
  echo "$out/$name.pem ($san)"
done
