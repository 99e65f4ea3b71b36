#!/usr/bin/env bash
# Makes a DDS-Security keystore in the SROS2 layout with openssl alone (sros2, the `ros2 security`
# CLI, is not installable here: docs/security.md). One self-signed CA (ECDSA P-256) is both the
# identity and the permissions CA, as sros2's default; each enclave gets a key, a certificate
# with CN = the enclave path, and a wildcard grant for the domain, signed by the CA (S/MIME,
# clear-signed, as sros2 signs); the governance is signed once for the keystore.
#   usage: launch_scripts/make_keystore.sh KEYSTORE_DIR [DOMAIN_ID] ENCLAVE...
#   e.g.   launch_scripts/make_keystore.sh out/keystore 0 /epc/mock_hardware /epc/operator
# Layout (sros2's _keystore.py / _enclave.py):
#   public/ca.cert.pem  (+ identity_ca.cert.pem, permissions_ca.cert.pem -> ca.cert.pem)
#   private/ca.key.pem  (+ identity_ca.key.pem, permissions_ca.key.pem -> ca.key.pem)
#   enclaves/governance.xml, enclaves/governance.p7s
#   enclaves/<enclave>/{cert.pem,key.pem,permissions.xml,permissions.p7s,
#                       identity_ca.cert.pem,permissions_ca.cert.pem,governance.p7s (symlinks)}
# The per-enclave names are the ones rmw_security_common (rmw_fastrtps, with
# ROS_SECURITY_KEYSTORE / ROS_SECURITY_ENCLAVE_OVERRIDE) and ros2-client's
# ContextOptions::enable_security(dir, "") read. Keys are unencrypted PKCS#8 (RustDDS 0.15 cannot
# read password-protected ones). Governance knobs: GOV_DISCOVERY_PROTECTION,
# GOV_LIVELINESS_PROTECTION, GOV_RTPS_PROTECTION, GOV_METADATA_PROTECTION, GOV_DATA_PROTECTION
# (sros2's defaults, except data NONE: see below); CERT_DAYS (3650). Existing keys are kept; the
# governance is rewritten when missing or when a GOV_* variable is set.
set -euo pipefail
KS=${1:?keystore dir}; shift
DOMAIN=0
if [[ ${1:-} =~ ^[0-9]+$ ]]; then DOMAIN=$1; shift; fi
[[ $# -ge 1 ]] || { echo "need at least one enclave name (e.g. /epc/arm)" >&2; exit 2; }
# Governance knobs (DDS-Security 1.1 §9.4.1.2); defaults are sros2's defaults.
DISC=${GOV_DISCOVERY_PROTECTION:-ENCRYPT}
LIVE=${GOV_LIVELINESS_PROTECTION:-ENCRYPT}
RTPS=${GOV_RTPS_PROTECTION:-SIGN}
META=${GOV_METADATA_PROTECTION:-ENCRYPT}
# RustDDS 0.15.1 cannot decode its own payload-protected (data_protection_kind ENCRYPT or SIGN, measured) samples whose
# encoded length is not a multiple of 4 (docs/security.md); metadata ENCRYPT still encrypts the whole DATA submessage.
DATA=${GOV_DATA_PROTECTION:-NONE}
DAYS=${CERT_DAYS:-3650}

mkdir -p "$KS"/{public,private,enclaves}
KS=$(cd "$KS" && pwd)
cd "$KS"
if [[ ! -f private/ca.key.pem ]]; then
  openssl ecparam -name prime256v1 -genkey -noout -out private/ca.key.tmp
  openssl pkcs8 -topk8 -nocrypt -in private/ca.key.tmp -out private/ca.key.pem; rm private/ca.key.tmp
  chmod 600 private/ca.key.pem
  openssl req -x509 -new -key private/ca.key.pem -sha256 -days "$DAYS" -subj "/CN=sros2CA" \
    -addext "basicConstraints=critical,CA:TRUE,pathlen:1" \
    -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" \
    -out public/ca.cert.pem
fi
for r in identity permissions; do
  ln -sf ca.cert.pem public/${r}_ca.cert.pem
  ln -sf ca.key.pem private/${r}_ca.key.pem
done

sign() { # sign IN OUT : S/MIME clear-signed (detached, text), as sros2 _sign_bytes
  openssl smime -sign -text -in "$1" -out "$2" -signer public/permissions_ca.cert.pem \
    -inkey private/permissions_ca.key.pem -md sha256
}

if [[ ! -f enclaves/governance.xml || -n "${GOV_DISCOVERY_PROTECTION:-}${GOV_LIVELINESS_PROTECTION:-}${GOV_RTPS_PROTECTION:-}${GOV_METADATA_PROTECTION:-}${GOV_DATA_PROTECTION:-}" ]]; then
cat > enclaves/governance.xml <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
    xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
    <domain_access_rules>
        <domain_rule>
            <domains>
              <id>$DOMAIN</id>
            </domains>
            <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
            <enable_join_access_control>true</enable_join_access_control>
            <discovery_protection_kind>$DISC</discovery_protection_kind>
            <liveliness_protection_kind>$LIVE</liveliness_protection_kind>
            <rtps_protection_kind>$RTPS</rtps_protection_kind>
            <topic_access_rules>
                <topic_rule>
                    <topic_expression>*</topic_expression>
                    <enable_discovery_protection>true</enable_discovery_protection>
                    <enable_liveliness_protection>true</enable_liveliness_protection>
                    <enable_read_access_control>true</enable_read_access_control>
                    <enable_write_access_control>true</enable_write_access_control>
                    <metadata_protection_kind>$META</metadata_protection_kind>
                    <data_protection_kind>$DATA</data_protection_kind>
                </topic_rule>
            </topic_access_rules>
        </domain_rule>
    </domain_access_rules>
</dds>
XML
sign enclaves/governance.xml enclaves/governance.p7s
fi

NB=$(date -u -d '-1 day' +%Y-%m-%dT%H:%M:%S); NA=$(date -u -d "+$DAYS days" +%Y-%m-%dT%H:%M:%S)
for E in "$@"; do
  [[ $E == /* ]] || E="/$E"
  D="enclaves${E}"; mkdir -p "$D"
  REL=$(realpath --relative-to="$D" "$KS")
  ln -sf "$REL/public/identity_ca.cert.pem" "$D/identity_ca.cert.pem"
  ln -sf "$REL/public/permissions_ca.cert.pem" "$D/permissions_ca.cert.pem"
  ln -sf "$REL/enclaves/governance.p7s" "$D/governance.p7s"
  if [[ ! -f $D/key.pem || ! -f $D/cert.pem ]]; then
    openssl ecparam -name prime256v1 -genkey -noout -out "$D/key.tmp"
    openssl pkcs8 -topk8 -nocrypt -in "$D/key.tmp" -out "$D/key.pem"; rm "$D/key.tmp"; chmod 600 "$D/key.pem"
    openssl req -new -key "$D/key.pem" -subj "/CN=${E//\//\\/}" -out "$D/req.csr"
    printf 'basicConstraints=CA:FALSE\n' > "$D/ext.cnf"
    openssl x509 -req -in "$D/req.csr" -CA public/identity_ca.cert.pem -CAkey private/identity_ca.key.pem \
      -set_serial "0x$(openssl rand -hex 16)" -days "$DAYS" -sha256 -extfile "$D/ext.cnf" -out "$D/cert.pem"
    rm -f "$D/req.csr" "$D/ext.cnf"
  fi
  # Wildcard grant like sros2's default policy (every topic, this domain).
  cat > "$D/permissions.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$E">
      <subject_name>CN=$E</subject_name>
      <validity>
        <not_before>$NB</not_before>
        <not_after>$NA</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id>$DOMAIN</id>
        </domains>
        <publish>
          <topics>
            <topic>*</topic>
          </topics>
        </publish>
        <subscribe>
          <topics>
            <topic>*</topic>
          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
  sign "$D/permissions.xml" "$D/permissions.p7s"
  openssl verify -CAfile public/identity_ca.cert.pem "$D/cert.pem" >/dev/null
  openssl smime -verify -in "$D/permissions.p7s" -CAfile public/permissions_ca.cert.pem -out /dev/null 2>/dev/null
done
openssl smime -verify -in enclaves/governance.p7s -CAfile public/permissions_ca.cert.pem -out /dev/null 2>/dev/null
echo "keystore ready: $KS (enclaves: $*)"
