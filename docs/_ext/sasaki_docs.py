"""Local Sphinx helpers of the sasaki site.

* ``.. cli-help:: module:function`` renders ``format_help()`` of an argparse
  parser and of each of its subcommands (recursively) as literal blocks, one
  section per command, so the CLI reference is the parser's own text.
* A docstring filter that runs before numpydoc: a parameter line
  ``name : text`` whose text opens an inline literal it does not close (the
  literal continues on the next line) is split into ``name`` and an indented
  description, so numpydoc does not cut the literal in two.
"""
from __future__ import annotations

import argparse
import importlib
import re

from docutils import nodes
from docutils.parsers.rst import Directive

_PARAM = re.compile(r"^(\s*)([A-Za-z_*][\w, *]*) : (.*)$")


def _subparsers(parser: argparse.ArgumentParser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            yield from action.choices.items()


class CliHelp(Directive):
    """The help of a parser and of its subcommands, one section each."""

    required_arguments = 1

    def run(self):
        module, func = self.arguments[0].split(":")
        parser = getattr(importlib.import_module(module), func)()
        return self._section(parser, parser.prog)

    def _section(self, parser, title):
        sec = nodes.section(ids=[nodes.make_id("cli " + title)])
        sec += nodes.title(text=title)
        text = parser.format_help()
        sec += nodes.literal_block(text, text)
        for name, sub in _subparsers(parser):
            sec += self._section(sub, f"{title} {name}")
        return [sec]


def _split_open_literals(app, what, name, obj, options, lines):
    for i, line in enumerate(lines):
        m = _PARAM.match(line)
        if m and m.group(3).count("``") % 2:
            indent, pname, rest = m.groups()
            lines[i] = f"{indent}{pname}"
            lines.insert(i + 1, f"{indent}    {rest}")


def setup(app):
    app.add_directive("cli-help", CliHelp)
    app.connect("autodoc-process-docstring", _split_open_literals, priority=100)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
