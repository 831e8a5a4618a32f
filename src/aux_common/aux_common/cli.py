"""
One help-text form for every executable of the workspace (argparse; pure, no rclpy).

``parser(package, executable, doc)`` gives an ArgumentParser whose usage line is
``ros2 run <package> <executable> ...``, whose description is the first paragraph of ``doc`` as
plain text (no reStructuredText markup, no repeated usage line) and whose options show their
defaults. ``deprecated_alias`` keeps an old option name working for one release, with a warning.
"""
from __future__ import annotations

import argparse
import re
import sys

# One name per concept across the executables: the canonical option and the names it replaced.
CANONICAL_OPTIONS = {
    '--ambient-temp-degc': ('--ambient-degc',),
    '--no-progress': ('--quiet',),
    '--plant-params-file': ('--base',),
}


class HelpFormatter(argparse.HelpFormatter):
    """Every option's help ends with its default, unless the default is empty or the help names it."""

    def _get_help_string(self, action):
        text = action.help or ''
        d = action.default
        empty = d is None or d is False or d is argparse.SUPPRESS or (isinstance(d, (str, list, tuple)) and not d)
        if action.option_strings and '%(default)' not in text and 'default' not in text and not empty:
            shown = ' '.join(map(str, d)).replace('%', '%%') if isinstance(d, (list, tuple)) else '%(default)s'
            text += f' (default: {shown})'
        return text


def plain(doc: str) -> str:
    """The first paragraph of a docstring as plain text: no ``code`` markup, no leading usage line."""
    first = (doc or '').strip().split('\n\n')[0]
    first = re.sub(r'^`{1,2}[^`]+`{1,2}:\s*', '', first)       # "``exe --output FILE``: ..." -> "..."
    first = re.sub(r'^ros2 run \S+ \S+:\s*', '', first)          # "ros2 run pkg exe: ..." -> "..."
    first = first.replace('``', '').replace('`', '')
    first = ' '.join(first.split())
    return first[:1].upper() + first[1:]


def parser(package: str, executable: str, doc: str, **kwargs) -> argparse.ArgumentParser:
    """The ArgumentParser of ``ros2 run <package> <executable>`` (see the module doc)."""
    kwargs.setdefault('formatter_class', HelpFormatter)
    return argparse.ArgumentParser(prog=f'ros2 run {package} {executable}', description=plain(doc), **kwargs)


class _Deprecated(argparse.Action):

    def __init__(self, option_strings, dest, new='', **kwargs):
        self.new = new
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        exe = parser.prog.split()[-1]
        print(f'{exe}: warning: {option_string} is deprecated and goes in the next release; use {self.new}',
              file=sys.stderr)
        setattr(namespace, self.dest, True if self.nargs == 0 else values)


def deprecated_alias(ap: argparse.ArgumentParser, old: str, new: str, **kwargs) -> None:
    """
    Accept ``old`` for the option ``new`` (same destination), hidden from --help, with a warning line.

    kwargs are the new option's type or nargs (``nargs=0`` for a flag).
    """
    action = next(a for a in ap._actions if new in a.option_strings)
    ap.add_argument(old, dest=action.dest, action=_Deprecated, new=new, help=argparse.SUPPRESS,
                    default=argparse.SUPPRESS, **kwargs)
