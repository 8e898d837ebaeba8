"""The DEM dataset as a package others can cite, check and reuse: its schemas (`schemas`),
its Frictionless Data Package descriptor with checksums, version and CHANGELOG
(`package`), the check of a folder against it (`verify`), the tidy long table (`export`)
and the recomputation of its processed numbers from its own files (`recompute`).

The campaign (validation/campaigns/jobs.py) checks the files it writes with `schemas`,
which imports nothing above validation.post; the other modules read processed folders.
"""
