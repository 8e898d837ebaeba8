"""The exit statuses of every `rheo` command (README.md, "Exit status"), in a module of
their own: the CLI's error boundary reads them even when an interrupted import left the
parts (numpy, scipy) half-loaded."""

EXIT_OK = 0
EXIT_INTERNAL = 1      # a bug: an exception the boundary does not expect
EXIT_BAD_INPUT = 2     # a parameter, file or folder given is wrong (argparse's own status)
EXIT_FAILED = 3        # a run or computation failed, or was interrupted
EXIT_ENVIRONMENT = 4   # a missing dependency (LAMMPS, MDAnalysis), memory, disk
