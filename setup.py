"""Build step of the sandfish package: ship the native plugin's C sources and compile them.

Everything else is declared in pyproject.toml. ``build_py`` is extended so that

- a wheel (``pip install .``, ``pip wheel .``, ``python -m build``) carries the sources of
  ``plugins/granular/`` as ``sandfish/native/csrc/`` and the library compiled from them,
  ``sandfish/native/libsandfish_granular-mujoco<X.Y.Z>-<hash>.so``;
- an editable install (``pip install -e .``, ``make install``) gets the library in the
  checkout's ``sandfish/native/`` (gitignored), compiled from ``plugins/granular/``.

The library is linked against the build environment's mujoco (a build requirement in
pyproject.toml); its file name carries that mujoco version, and the loader refuses it, with a
warning saying what to run, under another version (sandfish/native/builder.py). The compile
command is sandfish.native.builder.build, loaded here by path: the build environment has
mujoco but not sandfish's other dependencies.
"""

import importlib.util
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.dist import Distribution

ROOT = Path(__file__).resolve().parent
CHECKOUT_SOURCES = ROOT / "plugins" / "granular"
SHIPPED = ("*.c", "*.h", "README.md")


def _builder():
    spec = importlib.util.spec_from_file_location("sandfish_native_builder",
                                                  ROOT / "sandfish" / "native" / "builder.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class BuildPyWithPlugin(build_py):
    """build_py, then copy the plugin sources into the package and compile them."""

    def run(self):
        super().run()
        builder = _builder()
        if self.editable_mode:
            out, sources = ROOT / "sandfish" / "native", CHECKOUT_SOURCES
        else:
            out = Path(self.build_lib) / "sandfish" / "native"
            sources = out / builder.PACKAGED_SOURCES.name
            if sources.exists():
                shutil.rmtree(sources)
            sources.mkdir(parents=True)
            for pattern in SHIPPED:
                for f in sorted(CHECKOUT_SOURCES.glob(pattern)):
                    shutil.copy2(f, sources / f.name)
        path = builder.build(force=True, out_dir=out, source_dir=sources, absolute_rpath=False)
        print(f"sandfish: compiled the native granular plugin {path}")


class PlatformDistribution(Distribution):
    """The wheel holds a compiled library: tag it for the platform, not py3-none-any."""

    def has_ext_modules(self):
        return True


setup(cmdclass={"build_py": BuildPyWithPlugin}, distclass=PlatformDistribution)
