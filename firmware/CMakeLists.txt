# firmware/: the ATmega2560 servo firmware, its protocol codec and simavr harness.
