"""The console's views, one module each: Run, Gate, Robot, Log."""

from __future__ import annotations

from textual.widgets import Static, TabbedContent, TabPane


def put(widget: Static, content: str) -> None:
    """Update ``widget`` only if ``content`` changed (each update costs a repaint), and
    lay the screen out again only if its shape changed (a layout costs far more)."""
    old = widget.content
    if old == content:
        return
    same_shape = isinstance(old, str) and _shape(old) == _shape(content)
    widget.update(content, layout=not same_shape)


def _shape(text: str) -> tuple[int, int]:
    lines = text.split("\n")
    return len(lines), max(len(line) for line in lines)


class Views(TabbedContent):
    """The console's views. The view shown takes the focus, so that its keys, and only
    its, are live (a view without keys of its own takes none). A focus that lands in a
    hidden view does not bring that view forward, as it would in a plain
    :class:`TabbedContent`: focusing comes a few messages after the switch that asked for
    it, so it can only be a late one, from a view the operator has left by key since; it
    would take them back. The view shown keeps the focus instead."""

    def on_tabbed_content_tab_activated(self, event: TabbedContent.TabActivated) -> None:
        if event.pane.id == self.active:  # not a late message
            self.focus_shown()

    def on_tab_pane_focused(self, event: TabPane.Focused) -> None:
        if event.tab_pane.id != self.active:
            event.prevent_default()
            event.stop()
            self.screen.set_focus(None)
            self.focus_shown()

    def focus_shown(self) -> None:
        """Focus the view shown, if it takes the focus (the Gate view gives it to its table)."""
        pane = self.active_pane
        if pane is not None and pane.children:
            pane.children[0].focus()
