"""dln.progress: the long jobs' bars stay short in a log file (nohup, CI) and keep the
caller's settings."""
import io
import time

from dln.progress import bar


def test_bar_in_a_log_file_redraws_rarely(tmp_path):
    log = tmp_path / "train.log"
    with open(log, "w") as f:
        b = bar(range(40), desc="lp 1/30", file=f)
        for k in b:
            time.sleep(0.02)   # 0.8 s: a terminal's bar (every 0.1 s) would redraw about 8 times
            b.set_postfix(loss=f"{1.0 / (k + 1):.4f}")   # tqdm's own set_postfix redraws each call
            b.set_description("lp 1/30")
    text = log.read_text()
    draws = text.count("\r") + text.count("\n")
    assert "lp 1/30" in text and "40/40" in text   # the final state is written
    assert draws <= 3, f"{draws} redraws in 0.8 s"


def test_caller_settings_win():
    class Tty(io.StringIO):
        def isatty(self):
            return True
    b = bar(range(3), file=Tty(), mininterval=0.5)
    assert b.mininterval == 0.5
    b.close()
    b = bar(range(3), file=io.StringIO())
    assert b.mininterval == 30.0
    b.close()
