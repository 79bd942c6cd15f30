#!/usr/bin/env bash
# Two hosts of one LAN: two network namespaces of this test joined by a veth
# pair, addresses link-local. A publisher in one, a subscriber in the other:
# with ttl=1 in the URL the messages cross; with ttl=0 (LCM's default, one
# host only) they must not.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
probe=$build/tests/bus_probe

if [ "${1:-}" != inside ]; then
  exec unshare --user --map-root-user --net --fork -- bash "$0" inside
fi

# Host A is this namespace; host B a child namespace held open by a sleeper.
# --kill-child: the sleeper dies with its holder (it must not outlive the
# test, holding ctest's output open).
unshare --net --kill-child sleep 600 &
holder=$!
# Until the sleeper runs in its own namespace (no fixed wait: a busy machine
# may take longer to run unshare than any chosen pause).
own_ns=$(readlink /proc/self/ns/net)
host_b=
for _ in $(seq 300); do
  host_b=$(pgrep -P "$holder" sleep || true)
  ns=$(readlink "/proc/${host_b:-0}/ns/net" 2>/dev/null || true)
  [ -n "$host_b" ] && [ -n "$ns" ] && [ "$ns" != "$own_ns" ] && break
  host_b=
  sleep 0.1
done
[ -n "$host_b" ] || { kill "$holder" 2>/dev/null; echo "FAIL: host B's namespace did not appear"; exit 1; }
trap 'kill $host_b $holder 2>/dev/null || true' EXIT
in_b() { nsenter --target "$host_b" --net --preserve-credentials -- "$@"; }

ip link set lo up
ip link add veth_a type veth peer name veth_b netns "/proc/$host_b/ns/net"
ip addr add 169.254.76.1/24 dev veth_a
ip link set veth_a up multicast on
ip route add 224.0.0.0/4 dev veth_a
in_b ip link set lo up
in_b ip addr add 169.254.76.2/24 dev veth_b
in_b ip link set veth_b up multicast on
in_b ip route add 224.0.0.0/4 dev veth_b

url_lan="udpm://239.255.76.67:7667?ttl=1"
url_host="udpm://239.255.76.67:7667?ttl=0"

# The publisher runs until the listener is done (however late it subscribed),
# up to the listener's generous timeout.
in_b "$probe" listen LAN_TEST --count 5 --timeout 30 --lcm-url "$url_lan" &
listener=$!
"$probe" publish LAN_TEST --count 1000 --period 0.05 --lcm-url "$url_lan" >/dev/null &
publisher=$!
crossed=0
wait $listener && crossed=1
kill $publisher 2>/dev/null || true
wait $publisher 2>/dev/null || true
((crossed)) || { echo "FAIL: ttl=1 did not cross the veth link"; exit 1; }
echo "ok: ttl=1 crosses from host A to host B"

set +e
in_b "$probe" listen LAN_TEST --count 1 --timeout 2 --lcm-url "$url_host" 2>/dev/null &
listener=$!
sleep 0.5
"$probe" publish LAN_TEST --count 20 --period 0.05 --lcm-url "$url_host" >/dev/null
wait $listener
code=$?
set -e
[ $code -ne 0 ] || { echo "FAIL: ttl=0 left host A"; exit 1; }
echo "ok: ttl=0 stays on host A"
