"""Progress bars shared by the long jobs (collect, build_dataset, train, evaluate)."""
import sys


def bar(iterable=None, **kw):
    """A tqdm bar on stderr. When stderr is not a terminal (a log file under nohup), the bar
    redraws at most every 30 s, also when its description or postfix changes, so that a
    day of training leaves a log of kilobytes."""
    from tqdm import tqdm

    class Bar(tqdm):
        def set_postfix(self, ordered_dict=None, refresh=None, **kwargs):
            super().set_postfix(ordered_dict, refresh=self._redraw if refresh is None else refresh, **kwargs)

        def set_description(self, desc=None, refresh=None):
            super().set_description(desc, refresh=self._redraw if refresh is None else refresh)

    kw.setdefault("file", sys.stderr)
    kw.setdefault("dynamic_ncols", True)
    redraw = kw["file"].isatty()
    if not redraw:
        kw.setdefault("mininterval", 30.0)
    Bar._redraw = redraw
    return Bar(iterable, **kw)
