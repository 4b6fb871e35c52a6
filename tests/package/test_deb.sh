#!/bin/bash
# Package test (run as root on a disposable machine; tools/test.sh calls it):
# build the .deb with CPack, install it with apt, check its files, verify the
# systemd unit, run the installed daemon on the installed config, scrape its
# metrics, stop it with SIGTERM, and remove the package again.
set -euo pipefail
BUILD=${1:-build/release}
cd "$(dirname "$0")/../.."
(cd "$BUILD" && cpack -G DEB >/dev/null)
DEB=$(ls "$BUILD"/fgmcal_*_amd64.deb | head -1)
echo "package: $DEB"
for f in ./usr/bin/fgmcald ./usr/bin/fgmcal ./usr/bin/fgm-sim ./usr/bin/fgm-replay ./usr/bin/fgm-proxy ./usr/bin/fgm-archive \
         ./lib/systemd/system/fgmcald.service ./etc/fgmcald/fgmcald.toml ./var/lib/fgmcal/cal/ \
         ./usr/share/fgmcal/preflight/tha.toml ./usr/share/fgmcal/python/fgm_pb2.py \
         ./usr/lib/python3/dist-packages/fgmcal.pth; do
  dpkg-deb -c "$DEB" | awk '{print $6}' | grep -qx "$f" || { echo "missing in package: $f"; exit 1; }
done
dpkg-deb -I "$DEB" conffiles | grep -qx /etc/fgmcald/fgmcald.toml
apt-get install -y -qq "./$DEB" >/dev/null
trap 'dpkg -r fgmcal >/dev/null 2>&1 || true' EXIT
command -v fgmcald fgmcal fgm-sim fgm-archive >/dev/null
# The installed archive serves its page with the dygraphs the package depends on.
ATMP=$(mktemp -d)
fgm-archive --db "$ATMP/a.db" --input "ipc://$ATMP/none" --http 127.0.0.1:0 >"$ATMP/log" 2>&1 &
APID=$!
for _ in $(seq 50); do grep -q "HAPI server on" "$ATMP/log" && break; sleep 0.1; done
APORT=$(grep -o 'http://127.0.0.1:[0-9]*/hapi' "$ATMP/log" | head -1 | sed 's/.*:\([0-9]*\)\/hapi/\1/')
/usr/bin/python3 - "$APORT" <<'PY'
import json, sys, urllib.request
base = f"http://127.0.0.1:{sys.argv[1]}"
assert json.load(urllib.request.urlopen(base + "/hapi/capabilities", timeout=5))["status"]["code"] == 1200
js = urllib.request.urlopen(base + "/dygraph.min.js", timeout=5).read()
assert js == open("/usr/share/javascript/dygraphs/dygraph.min.js", "rb").read()
print("fgm-archive from the package: HAPI and the page's chart library served")
PY
kill -TERM $APID; wait $APID; rm -rf "$ATMP"
# tools/install-deps.sh installs systemd: a unit that is not verified is a failure.
command -v systemd-analyze >/dev/null || { echo "systemd-analyze missing: cannot verify the unit"; exit 1; }
systemd-analyze verify /lib/systemd/system/fgmcald.service
echo "systemd-analyze verify: ok"
# The installed tool builds a record from the installed tables.
fgmcal build --components /usr/share/fgmcal/preflight/tha.toml \
  --overlay /usr/share/fgmcal/preflight/assumed/tha_section4.toml --out /var/lib/fgmcal/cal/tha_fgmcal.txt
TMP=$(mktemp -d)
fgmcald --config /etc/fgmcald/fgmcald.toml --input "ipc://$TMP/in" --output "ipc://$TMP/out" \
  --metrics 127.0.0.1:0 --stats-file "$TMP/stats.json" >"$TMP/log" 2>&1 &
PID=$!
for _ in $(seq 50); do grep -q "metrics on" "$TMP/log" && break; sleep 0.1; done
PORT=$(grep -o '127.0.0.1:[0-9]*/metrics' "$TMP/log" | sed 's/.*:\([0-9]*\)\/metrics/\1/')
fgm-sim --output "ipc://$TMP/in" --cal-dir /var/lib/fgmcal/cal --frames 5 --max --quiet
sleep 0.5
/usr/bin/python3 - "$PORT" <<'PY'
import sys, urllib.request
text = urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/metrics", timeout=5).read().decode()
assert 'fgmcald_frames_out_total{probe="tha",coordinates="ssl"} 5' in text, text[:2000]
assert urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/healthz", timeout=5).status == 200
print("installed fgmcald: 5 frames calibrated, /metrics and /healthz answered")
PY
# The installed Python client imports under Debian's interpreter, from any directory.
(cd / && /usr/bin/python3 -c "import fgmclient, fgmclient.recording; from fgmclient._proto import pb; \
print('installed Python client: fgmclient imports,', pb.SslFrame.DESCRIPTOR.full_name)")
kill -TERM $PID
wait $PID
grep -q "stopped cleanly" "$TMP/log"
# CURVE under the hardened unit's rules: the key stays root's and 0600; the
# unprivileged service reads the copy systemd hands it (LoadCredential=).
fgmcald keygen --out /etc/fgmcald/server >/dev/null
test "$(stat -c %a /etc/fgmcald/server.key)" = 600
NOBODY=$(mktemp -d) && chown nobody "$NOBODY"
CRED=$(mktemp -d) && cp /etc/fgmcald/server.key "$CRED/server.key"
chown -R nobody "$CRED" && chmod 0400 "$CRED/server.key" && chmod 0500 "$CRED"
/usr/bin/python3 -c "import zmq; print(zmq.curve_keypair()[0].decode())" >"$NOBODY/clients.pub"
printf '[security]\ncurve_output = true\nkey_file = "server.key"\nallowed_subscribers = "%s/clients.pub"\n' "$NOBODY" \
  >"$NOBODY/curve.toml"
sed 's|key_file = "server.key"|key_file = "/etc/fgmcald/server.key"|' "$NOBODY/curve.toml" >"$NOBODY/curve_abs.toml"
chmod 0644 "$NOBODY/clients.pub" "$NOBODY/curve.toml" "$NOBODY/curve_abs.toml"
run_as_nobody() { setpriv --reuid=nobody --regid=nogroup --clear-groups "$@"; }
# Without the credential the service user cannot read the key (the finding): a clear error.
if run_as_nobody env -u CREDENTIALS_DIRECTORY fgmcald --config "$NOBODY/curve_abs.toml" --input "ipc://$NOBODY/in" \
    --output "ipc://$NOBODY/out" >"$NOBODY/log0" 2>&1; then
  echo "fgmcald started as nobody without its credential"; exit 1
fi
grep -q "/etc/fgmcald/server.key: cannot open: Permission denied" "$NOBODY/log0" || { cat "$NOBODY/log0"; exit 1; }
# (setpriv itself, not the shell function: $! must be the daemon's pid, setpriv and env exec it)
setpriv --reuid=nobody --regid=nogroup --clear-groups env CREDENTIALS_DIRECTORY="$CRED" fgmcald \
  --config "$NOBODY/curve.toml" --input "ipc://$NOBODY/in" --output "ipc://$NOBODY/out" >"$NOBODY/log" 2>&1 &
PID=$!
for _ in $(seq 50); do grep -q "started" "$NOBODY/log" && break; sleep 0.1; done
grep -q "started" "$NOBODY/log" || { cat "$NOBODY/log"; exit 1; }
sleep 0.5
kill -TERM $PID
wait $PID
grep -q "stopped cleanly" "$NOBODY/log"
echo "installed fgmcald: CURVE key read as a credential by an unprivileged user"
rm -rf "$NOBODY" "$CRED" /etc/fgmcald/server.key /etc/fgmcald/server.pub
rm -f /var/lib/fgmcal/cal/tha_fgmcal.txt
rm -rf "$TMP"
dpkg -r fgmcal >/dev/null
trap - EXIT
echo "package test passed"
