"""Sphinx configuration of mrcontrol's documentation site (issue 29): the pages of docs/ as the user guide
(Markdown, through MyST), an API reference generated from the numpydoc docstrings, the architecture page first.

Built with warnings as errors by ``.ci/run``::

    sphinx-build -W --keep-going -b html docs docs/_build/html
"""

from __future__ import annotations

import mrcontrol

project = "mrcontrol"
author = "the mrcontrol developers"
release = version = mrcontrol.__version__
extensions = ["myst_parser", "numpydoc", "sphinx.ext.autodoc", "sphinx.ext.autosummary", "sphinx.ext.mathjax"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "figures/*.md"]
html_theme = "alabaster"
# the user guide's Markdown: heading anchors for links between pages (#the-clairvoyant-optimal-bound)
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]
# the API reference: one page per module of the package, its public names (__all__) documented
autosummary_generate = True
autodoc_default_options = {"members": True, "ignore-module-all": True}
numpydoc_show_class_members = False
# a method documents itself or nothing: the standard library's docstrings (an executor's submit) are not ours
autodoc_inherit_docstrings = False
numpydoc_validation_checks: set[str] = set()
# a page links to files of the clone (design files, tests, benchmarks) that are no page of the site: MyST says
# each such link is not a document; they stay links for the reader of the Markdown on the forge
suppress_warnings = ["myst.xref_missing"]


def _skip_aliases(app, what, name, obj, skip, options):
    """A type alias (``Point = dict[str, float]``) is no class to document: its signature cannot be formatted."""
    import types
    import typing

    if isinstance(obj, (types.GenericAlias, typing._GenericAlias)):   # noqa: SLF001 - typing's alias type
        return True
    return None


def setup(app):
    app.connect("autodoc-skip-member", _skip_aliases)
