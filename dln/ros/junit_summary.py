"""Sums JUnit XML files (ctest, pytest, rostest) under a folder into one line.

Prints each failing case, then "N passed, N failed". Exit status 1 when anything failed
or no test ran at all. rostest writes one XML per test file plus a summary file of its
own (rostest-*.xml / *_rostest*) that repeats the cases; those are skipped.
"""
import pathlib
import sys
import xml.etree.ElementTree as ET


def cases(path):
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        print(f"junit_summary: {path}: unreadable XML ({err}); counted as a failure")
        yield (str(path), False)
        return
    for case in root.iter("testcase"):
        failed = any(child.tag in ("failure", "error") for child in case)
        skipped = any(child.tag == "skipped" for child in case) or case.get("status") in ("notrun", "disabled")
        if skipped and not failed:
            continue
        yield (f"{case.get('classname', '')}.{case.get('name', '')}", not failed)


def main(folder):
    passed = failed = 0
    for path in sorted(pathlib.Path(folder).rglob("*.xml")):
        if path.name.startswith("rostest-") or "MISSING" in path.name:
            # rostest's per-launch wrapper: counted only when it records a failure (e.g. a
            # test node that never reported), since its cases repeat the node's own file.
            for name, ok in cases(path):
                if not ok:
                    print(f"FAILED {name} ({path.name})")
                    failed += 1
            continue
        for name, ok in cases(path):
            if ok:
                passed += 1
            else:
                failed += 1
                print(f"FAILED {name} ({path.name})")
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 and passed > 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
