#!/usr/bin/env bash
# Writes the servo firmware to the real Arduino Mega 2560 through its bootloader
# (avrdude, "wiring" protocol at 115200 baud). Called by `make flash` as
#   bash firmware/flash.sh <build dir>
# and never by the tests. Settings, all optional:
#   ARDOP_PORT   serial port of the board      (default /dev/ttyACM0)
#   ARDOP_HEX    image to write                (default <build dir>/firmware/ardop_firmware.hex)
#   AVRDUDE      avrdude binary                (default avrdude)
# The port must not be open in another program (close the controller first). After
# flashing, the board resets and comes up disarmed: no servo moves until the host ARMs.
set -euo pipefail

build_dir=${1:-build}
port=${ARDOP_PORT:-/dev/ttyACM0}
hex=${ARDOP_HEX:-$build_dir/firmware/ardop_firmware.hex}
avrdude=${AVRDUDE:-avrdude}
# The MCU from the board header, the one place it is written.
mcu=$(sed -n 's/^#define ARDOP_BOARD_MCU "\([a-z0-9]*\)".*/\1/p' \
  "$(dirname "$0")/board/board_mega2560.h")
if [[ -z "$mcu" ]]; then
  echo "flash: no ARDOP_BOARD_MCU in firmware/board/board_mega2560.h" >&2
  exit 1
fi

if [[ ! -f "$hex" ]]; then
  echo "flash: $hex not found; run 'make' first" >&2
  exit 1
fi
if ! command -v "$avrdude" >/dev/null; then
  echo "flash: $avrdude not installed (make deps installs avrdude)" >&2
  exit 1
fi
if [[ ! -e "$port" ]]; then
  echo "flash: no board at $port (set ARDOP_PORT)" >&2
  exit 1
fi

echo "flash: writing $hex to the $mcu on $port"
# -D: the bootloader erases what it writes; a chip erase would remove the bootloader.
exec "$avrdude" -p "$mcu" -c wiring -P "$port" -b 115200 -D -U "flash:w:$hex:i"
