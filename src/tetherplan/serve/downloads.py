"""The tab's downloads: the plan file, its exports and the animation.

A part of :class:`~tetherplan.serve.session.Session`, which holds the state these methods use."""

from __future__ import annotations

from ..cell.robot import ARMS
from ..errors import TetherplanError
from ..io.export import check_ur_arm, controller_names, export


class DownloadsPart:
    """The tab's downloads."""

    # -- outputs ------------------------------------------------------------------------
    def _download(self, name: str, content: object) -> None:
        """Send a file made here, in memory, to this tab (nothing the client names is read or written)."""
        try:
            data = content()
        except TetherplanError as exc:
            self.message.content = f"⚠ {exc}"
            return
        self.client.send_file_download(name, data, save_immediately=True)
        self.message.content = f"sent {name} ({len(data)} bytes)"

    def _export(self, name: str, fmt: str | None) -> None:
        with self.lock:
            text, track = self.texts.get("A"), self.tracks["A"]
        if track is None:
            return
        if fmt is None:
            self._download(name, lambda: text.encode())
        elif fmt == "csv":
            self._download(name, lambda: export(track.plan, fmt, None, "plan.json").encode())
        else:
            if fmt == "urscript" and not self._said(lambda: [check_ur_arm(self.cell, arm) for arm in ARMS]):
                return
            stem, suffix = name.rsplit(".", 1)
            names = controller_names(self.cell)
            for arm in ARMS:
                self._download(f"{stem}_{arm}.{suffix}", lambda arm=arm: export(track.plan, fmt, arm, "plan.json", names).encode())

    def _html(self) -> bytes:
        from ..viz.animation import animate

        track = self.tracks["A"]
        return animate(self.cell, track.plan).html.encode()
