"""The program's name, which starts every message of ``fsw-plan``'s commands."""

PROGRAM = "fsw-plan"
