"""FMU sources, one folder per FMU, and the builder that packages them (``fmus.builder``)."""
