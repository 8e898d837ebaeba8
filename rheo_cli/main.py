"""Entry point of the `rheo` console script.

Each part of the project registers its own sub-commands; this module only wires them
and turns the library's errors into a one-line message and exit status 2.
"""
import argparse
import sys

from rheo_cli import campaign_cmd, dem_cmd, model_cmd, post_cmd, validate_cmd


def build_parser():
    parser = argparse.ArgumentParser(
        prog="rheo",
        description="Non-local rheology of dense granular flows: model, DEM runs, validation.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    model_cmd.register(commands)
    dem = dem_cmd.register(commands)
    post_cmd.register_dem(dem)
    campaign_cmd.register(dem)
    validate_cmd.register(commands)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = args.func(args)
    except (ValueError, RuntimeError, FileNotFoundError, FileExistsError) as err:
        print(f"rheo: error: {err}", file=sys.stderr)
        return 2
    return status or 0


if __name__ == "__main__":
    sys.exit(main())
