"""The one error type for bad user input: the CLI prints it and exits with code 2."""

from __future__ import annotations


class InputError(Exception):
    """A file or value a user gave is wrong; the message names the file, entry and fix."""

    def __init__(self, source: str, where: str, problem: str) -> None:
        self.source, self.where, self.problem = source, where, problem
        super().__init__(f"{source}: {where}: {problem}" if where else f"{source}: {problem}")
