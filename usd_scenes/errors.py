"""The one exception type the loader raises for bad input."""

from __future__ import annotations


class SceneError(ValueError):
    """Bad scene input, located by file, prim path and attribute.

    The message always names all three, so a CLI can print it as its one-line error. A
    stage-level problem (missing file, broken layer) uses prim "/" and attribute "-".
    """

    def __init__(self, file: str, prim: str, attribute: str, message: str) -> None:
        self.file = str(file)
        self.prim = prim or "/"
        self.attribute = attribute or "-"
        self.message = message
        super().__init__(f"{self.file}: prim {self.prim}, attribute {self.attribute}: {message}")
