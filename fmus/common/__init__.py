"""Shared runtime pieces of the FMUs: the slave base class and fixed-step integrators."""
