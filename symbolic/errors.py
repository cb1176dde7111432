"""The one base class of a user's error: anything a user can get wrong (a model file, an
option, a path, an untested dependency) raises a subclass of ``UsageError``; the command
line turns it into one line on stderr and exit status 2 in one place (harness.cli.main).

It lives at the bottom of the data flow (symbolic <- codegen <- harness) so that every room
can raise it."""

from __future__ import annotations


class UsageError(Exception):
    """A user's error; ``str()`` is one line that names what is wrong."""
