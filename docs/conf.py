"""Sphinx configuration of ezr's documentation (``make docs``)."""

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent / "src"))
os.environ.setdefault("MUJOCO_GL", "egl")

import ezr

project = "ezr"
author = "the ezr authors"
copyright = "the ezr authors, MIT licence"
release = ezr.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "ezr_reference",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "_ext"]
myst_enable_extensions = ["deflist"]
myst_heading_anchors = 3

autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_default_options = {"members": True, "show-inheritance": False}
napoleon_google_docstring = True
napoleon_numpy_docstring = False
# Dataclass fields are documented in ``Attributes:``; as :ivar: fields they do not
# duplicate the attribute entries autodoc writes for the same fields.
napoleon_use_ivar = True
napoleon_attr_annotations = False

html_theme = "furo" if __import__("importlib").util.find_spec("furo") else "alabaster"
html_title = f"ezr {release}"
