"""Progress bars shared by the long jobs (collect, build_dataset, train, evaluate)."""
import sys


def bar(iterable=None, **kw):
    """A tqdm bar on stderr. When stderr is not a terminal (a log file under nohup), the bar
    redraws at most every 30 s, so that a day of training leaves a log of kilobytes."""
    from tqdm import tqdm
    kw.setdefault("file", sys.stderr)
    kw.setdefault("dynamic_ncols", True)
    if not kw["file"].isatty():
        kw.setdefault("mininterval", 30.0)
    return tqdm(iterable, **kw)
