"""Build hook of the robotnode package: copies the repo's DBC files (docs/robot*.dbc, generated
from the protocol's message table) into the package, so an installed client carries the
contract it was built with. `pip install ./python` builds in the tree, where ../docs exists;
a build without it fails loudly."""
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

DOCS = Path(__file__).resolve().parent.parent / "docs"
DBCS = ["robot.dbc", "robot-rrp.dbc", "robot-link.dbc"]


class BuildPyWithDbc(build_py):
    def run(self):
        super().run()
        out = Path(self.build_lib) / "robotnode" / "dbc"
        out.mkdir(parents=True, exist_ok=True)
        for name in DBCS:
            src = DOCS / name
            if not src.is_file():
                raise SystemExit(f"robotnode build: {src} is missing (build from the repository)")
            shutil.copyfile(src, out / name)


setup(cmdclass={"build_py": BuildPyWithDbc})
