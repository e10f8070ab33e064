"""Checks ETH/UCY recordings: one summary line per good file, one error line per bad one.

    /usr/bin/python3 -m dln.worlds.crowds FILE...     (exit status 1 when a file is bad)
"""
import sys

from dln.worlds.crowds.recording import RecordingError, read_recording


def main(argv=None):
    paths = sys.argv[1:] if argv is None else argv
    if not paths:
        print("usage: python3 -m dln.worlds.crowds FILE...", file=sys.stderr)
        return 2
    status = 0
    for path in paths:
        try:
            rec = read_recording(path)
        except RecordingError as e:
            print("crowds: error: %s" % e, file=sys.stderr)
            status = 1
            continue
        x0, y0, x1, y1 = rec.extent()
        rows = sum(len(tr.t) for tr in rec.tracks.values())
        print("%s: %d pedestrians, %d samples, %.1f-%.1f s every %.2f s, x %.2f to %.2f m, y %.2f to %.2f m"
              % (path, len(rec.tracks), rows, rec.start, rec.end, rec.step, x0, x1, y0, y1))
    return status


if __name__ == "__main__":
    sys.exit(main())
