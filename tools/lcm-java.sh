#!/usr/bin/env bash
# Starts LCM's Java GUIs with the message catalogue's jar on the class path, so
# every ARDOP channel decodes (`make spy`, `make logplayer-gui LOG=...`).
# Debian 12's lcm-spy and lcm-logplayer-gui wrappers cannot be used: they pass
# -Xincgc, which Java 17 rejects, and set their own -cp, so CLASSPATH is
# ignored. This script runs the same main classes with java -cp itself.
#
#   tools/lcm-java.sh <build-dir> spy [--lcm-url=URL] [lcm-spy options...]
#   tools/lcm-java.sh <build-dir> logplayer <log-file> [--lcm-url=URL] [options...]
#
# The LCM URL is LCM's own default, or $LCM_DEFAULT_URL, unless --lcm-url is given.
set -euo pipefail

usage() {
  echo "usage: $0 <build-dir> spy [lcm-spy options...]" >&2
  echo "       $0 <build-dir> logplayer <log-file> [lcm-logplayer-gui options...]" >&2
  exit 64
}
(($# >= 2)) || usage
build_dir=$1
mode=$2
shift 2

LCM_JAR=${LCM_JAR:-/usr/share/java/lcm.jar}
JCHART2D_JAR=${JCHART2D_JAR:-/usr/share/java/jchart2d.jar}
types_jar=$build_dir/ardop_lcmtypes.jar
for jar in "$LCM_JAR" "$JCHART2D_JAR"; do
  if [ ! -f "$jar" ]; then
    echo "lcm-java.sh: $jar is missing; run \`make deps\` (liblcm-java, libjchart2d-java)" >&2
    exit 1
  fi
done
if [ ! -f "$types_jar" ]; then
  echo "lcm-java.sh: $types_jar is missing; run \`make\` (or cmake --build $build_dir --target ardop_lcmtypes_jar)" >&2
  exit 1
fi
# A headless Java runtime (default-jdk-headless alone) has no AWT for X11 and
# the GUIs would die with an UnsatisfiedLinkError; say so in one line instead.
java_home=$(dirname "$(dirname "$(readlink -f "$(command -v java)")")")
if [ ! -f "$java_home/lib/libawt_xawt.so" ]; then
  echo "lcm-java.sh: $java_home is a headless Java runtime; install default-jre (\`make deps\`)" >&2
  exit 1
fi
if [ -z "${DISPLAY:-}" ] && [ -z "${WAYLAND_DISPLAY:-}" ]; then
  echo "lcm-java.sh: no display (DISPLAY is unset); use \`ssh -X\`, or the terminal spy build/bin/ardop-spy" >&2
  exit 1
fi

# lcm.jar's spy finds LCM types by scanning the class path, so our jar must
# be on it; IPv4 because LCM's UDP multicast is IPv4 only.
class_path=$LCM_JAR:$JCHART2D_JAR:$(realpath "$types_jar")
java_options=(-Djava.net.preferIPv4Stack=true -Xmx512m -ea -cp "$class_path")

case "$mode" in
  spy)
    exec java "${java_options[@]}" lcm.spy.Spy "$@"
    ;;
  logplayer)
    if (($# == 0)) || [ -z "$1" ]; then
      echo "lcm-java.sh: which log? e.g. \`make logplayer-gui LOG=logs/<file>.lcm\`" >&2
      exit 64
    fi
    log_file=$1
    shift
    if [ ! -f "$log_file" ]; then
      echo "lcm-java.sh: no log file $log_file" >&2
      exit 1
    fi
    exec java "${java_options[@]}" lcm.logging.LogPlayer "$@" "$log_file"
    ;;
  *)
    usage
    ;;
esac
