#!/usr/bin/env bash
# make-certs.sh — a test certificate authority and certificates for geartwin's Zenoh TLS links.
#
#   docs/production/make-certs.sh [-d DIR] [-days N] NAME COMMON_NAME [SAN ...]
#
# Makes, in DIR (default: ./tls):
#   ca.key, ca.crt        the CA (made once; reused while ca.key exists, so every certificate of
#                         a site chains to the same root_ca_certificate)
#   NAME.key, NAME.crt    a certificate of COMMON_NAME signed by the CA, with every SAN given
#                         (default: COMMON_NAME). A SAN that looks like an IPv4/IPv6 address is
#                         written as IP:, anything else as DNS:. The certificate is usable as a
#                         TLS server (listen_certificate) and as a TLS client (connect_certificate
#                         for mTLS), so the same script makes router, node and client certificates.
#
# Examples:
#   make-certs.sh -d /etc/geartwin/tls router router.site-a.example router.site-a.example 10.1.0.2
#   make-certs.sh -d /etc/geartwin/tls node   node.site-a.example   node.site-a.example 10.1.0.5
#   make-certs.sh -d /etc/geartwin/tls daq-wt07 daq-wt07            # mTLS client, CN = daq-wt07
#   make-certs.sh -d /tmp/t node localhost localhost 127.0.0.1      # what tests/security.rs makes
#
# The keys are EC P-256 (PKCS#8), which Zenoh's TLS link (rustls) reads. This is a *test* CA:
# in production use your PKI, or keep ca.key offline. Private keys are written 0600.
set -euo pipefail

usage() { sed -n '2,20p' "$0" >&2; exit 2; }

dir=tls
days=825
while [ $# -gt 0 ]; do
  case "$1" in
    -d) dir="$2"; shift 2 ;;
    -days) days="$2"; shift 2 ;;
    -h|--help) usage ;;
    --) shift; break ;;
    -*) echo "make-certs.sh: unknown option $1" >&2; usage ;;
    *) break ;;
  esac
done
[ $# -ge 2 ] || usage
name="$1"; cn="$2"; shift 2
[ $# -gt 0 ] || set -- "$cn"

if ! command -v openssl >/dev/null 2>&1; then
  echo "make-certs.sh: openssl is not installed (apt-get install openssl)" >&2
  exit 3
fi
case "$name" in
  */*|.*|"") echo "make-certs.sh: NAME must be a plain file stem, got '$name'" >&2; exit 2 ;;
esac

mkdir -p "$dir"
umask 077

if [ ! -f "$dir/ca.key" ]; then
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$dir/ca.key" 2>/dev/null
  openssl req -x509 -new -key "$dir/ca.key" -sha256 -days 3650 \
    -subj "/O=geartwin/CN=geartwin test CA" \
    -addext "basicConstraints=critical,CA:TRUE" \
    -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -addext "subjectKeyIdentifier=hash" \
    -out "$dir/ca.crt"
  chmod 0644 "$dir/ca.crt"
fi

sans=""
for s in "$@"; do
  if [[ "$s" =~ ^[0-9]+\.[0-9]+\.[0-9]+\.[0-9]+$ || "$s" == *:* ]]; then
    sans="${sans:+$sans,}IP:$s"
  else
    sans="${sans:+$sans,}DNS:$s"
  fi
done

ext="$(mktemp)"
csr="$(mktemp)"
trap 'rm -f "$ext" "$csr"' EXIT
cat >"$ext" <<EOF
basicConstraints=critical,CA:FALSE
keyUsage=critical,digitalSignature
extendedKeyUsage=serverAuth,clientAuth
subjectKeyIdentifier=hash
authorityKeyIdentifier=keyid,issuer
subjectAltName=$sans
EOF

openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$dir/$name.key" 2>/dev/null
openssl req -new -key "$dir/$name.key" -subj "/O=geartwin/CN=$cn" -out "$csr"
openssl x509 -req -in "$csr" -CA "$dir/ca.crt" -CAkey "$dir/ca.key" \
  -set_serial "0x$(openssl rand -hex 16)" -days "$days" -sha256 \
  -extfile "$ext" -out "$dir/$name.crt" 2>/dev/null
chmod 0644 "$dir/$name.crt"
chmod 0600 "$dir/$name.key"
echo "$dir/$name.crt: CN=$cn, SAN $sans, signed by $dir/ca.crt"
