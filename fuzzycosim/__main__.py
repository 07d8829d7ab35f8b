"""``python -m fuzzycosim``: the command line."""

from fuzzycosim.cli import console_main

console_main()
