"""DDS security (issue 11, section 6), what can be checked with the packages installable here
(docs/security.md has the whole measurement):

- launch_scripts/make_keystore.sh makes an SROS2-layout keystore with openssl alone: every
  enclave's certificate chains to the CA with CN = the enclave path, the governance and each
  permissions file are S/MIME-signed by the permissions CA, and a certificate from another CA
  does not verify against this keystore.
- rclpy from PyPI (rmw_fastrtps with Fast DDS 3.2 built with HAVE_SECURITY 0) cannot create a
  node once ROS_SECURITY_ENABLE finds an enclave, under Enforce and Permissive alike: no secure
  rclpy peer exists here. The test pins that measured fact, so that a wheel that gains security
  turns it red and the secure-stack tests can be written.
"""
import os
import pathlib
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = REPO / "launch_scripts" / "make_keystore.sh"


def openssl(*args, **kw):
    return subprocess.run(["openssl", *args], capture_output=True, text=True, **kw)


@pytest.fixture(scope="module")
def keystore(tmp_path_factory):
    ks = tmp_path_factory.mktemp("keystore") / "ks"
    out = subprocess.run(["bash", str(SCRIPT), str(ks), "7", "/epc/robot", "/epc/operator"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    return ks


def test_make_keystore_makes_the_sros2_layout_signed_by_its_ca(keystore, tmp_path):
    ca = keystore / "public" / "ca.cert.pem"
    for e in ("robot", "operator"):
        d = keystore / "enclaves" / "epc" / e
        for f in ("cert.pem", "key.pem", "permissions.xml", "permissions.p7s", "identity_ca.cert.pem",
                  "permissions_ca.cert.pem", "governance.p7s"):
            assert (d / f).exists(), f"{d / f} missing"
        assert openssl("verify", "-CAfile", str(ca), str(d / "cert.pem")).returncode == 0
        subject = openssl("x509", "-in", str(d / "cert.pem"), "-noout", "-subject").stdout
        assert f"CN = /epc/{e}" in subject, subject
        signed = openssl("smime", "-verify", "-in", str(d / "permissions.p7s"), "-CAfile", str(ca))
        assert signed.returncode == 0, signed.stderr
        assert f"<subject_name>CN=/epc/{e}</subject_name>" in signed.stdout and "<id>7</id>" in signed.stdout
    gov = openssl("smime", "-verify", "-in", str(keystore / "enclaves" / "governance.p7s"), "-CAfile", str(ca))
    assert gov.returncode == 0, gov.stderr
    assert "<allow_unauthenticated_participants>false</allow_unauthenticated_participants>" in gov.stdout
    # data NONE + metadata ENCRYPT: RustDDS 0.15.1's payload protection cannot decode its own
    # samples of a length not a multiple of 4 (docs/security.md); the submessage is encrypted.
    assert "<data_protection_kind>NONE</data_protection_kind>" in gov.stdout
    assert "<metadata_protection_kind>ENCRYPT</metadata_protection_kind>" in gov.stdout
    # A certificate from another CA does not verify against this keystore's CA.
    other = tmp_path / "other"
    assert subprocess.run(["bash", str(SCRIPT), str(other), "/epc/intruder"], capture_output=True).returncode == 0
    foreign = openssl("verify", "-CAfile", str(ca), str(other / "enclaves" / "epc" / "intruder" / "cert.pem"))
    assert foreign.returncode != 0, foreign.stdout


@pytest.mark.parametrize("strategy", ["Enforce", "Permissive"])
def test_rclpy_from_pypi_cannot_create_a_secure_node(keystore, strategy):
    env = dict(os.environ, ROS_SECURITY_ENABLE="true", ROS_SECURITY_STRATEGY=strategy,
               ROS_SECURITY_KEYSTORE=str(keystore), ROS_SECURITY_ENCLAVE_OVERRIDE="/epc/operator",
               ROS_DOMAIN_ID="7")
    code = ("import rclpy\nrclpy.init()\n"
            "try:\n    rclpy.create_node('secure_probe')\n    print('CREATED')\n"
            "except Exception as e:\n    print('REFUSED', e)\n")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    text = out.stdout + out.stderr
    assert "Found security directory" in text and "enclaves/epc/operator" in text, text
    assert "REFUSED" in text and "doesn't have the security libraries" in text, text
