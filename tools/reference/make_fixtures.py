#!/usr/bin/python3
"""tools/reference/make_fixtures.py — regenerates every PyTorch parity fixture with one command.

    /usr/bin/python3 tools/reference/make_fixtures.py [--only NAME ...]

Imports each tools/reference/fixtures_*.py module (in name order) and calls its generate(root), where
root is <repo>/tests/fixtures; each module chooses its own subfolder below it (e.g. kernels/). Modules
seed their own generators, so running this twice gives the same files.
"""
import argparse
import importlib.util
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent.parent


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=None,
                        help="module names without the fixtures_ prefix (default: all)")
    parser.add_argument("--root", default=str(REPO / "tests" / "fixtures"),
                        help="fixtures root folder (default: <repo>/tests/fixtures)")
    args = parser.parse_args()
    root = pathlib.Path(args.root)
    root.mkdir(parents=True, exist_ok=True)
    modules = sorted(HERE.glob("fixtures_*.py"))
    if not modules:
        print("no tools/reference/fixtures_*.py modules found", file=sys.stderr)
        return 1
    sys.path.insert(0, str(HERE))  # lets the modules import shared helpers beside them
    for path in modules:
        short = path.stem[len("fixtures_"):]
        if args.only is not None and short not in args.only:
            continue
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        if not hasattr(module, "generate"):
            print(f"{path.name}: has no generate(out_dir)", file=sys.stderr)
            return 1
        print(f"[make_fixtures] {path.name}")
        module.generate(root)
    return 0


if __name__ == "__main__":
    sys.exit(main())
