#!/usr/bin/env python3
"""bad_input_table.py BUILD_DIR: runs every ctest test labelled bad-input (tests/services/
bad_input_cases.cmake) and prints the table of docs/bad-input.md: the case, the command, and the
message it really gets. A test that fails is marked so in the table and makes the script exit 1.

bad_input_table.py BUILD_DIR --check PAGE: runs nothing; checks that PAGE's table has one row per
case, with the case's text and command, in the cases' order (exit 1, naming the rows that differ)."""
import concurrent.futures
import json
import os
import re
import subprocess
import sys

SOURCE = os.path.realpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))


def tests(build):
    listing = subprocess.run(["ctest", "--test-dir", build, "--show-only=json-v1", "-L", "bad-input"],
                             capture_output=True, text=True, check=True)
    for test in json.loads(listing.stdout)["tests"]:
        if not test["name"].startswith("cli/bad-input/"):
            continue  # the fixture's cleanup, which ctest adds to the selection
        properties = {p["name"]: p["value"] for p in test.get("properties", [])}
        env = dict(e.split("=", 1) for e in properties.get("ENVIRONMENT", []))
        yield test["name"], env.get("BAD_INPUT_CASE", test["name"]), test["command"]


def shorten(text, build):
    """Paths relative to the repository, binaries by their name, random ports as PORT."""
    text = text.replace(os.path.join(build, "bin") + "/", "")
    text = text.replace(os.path.join(build, "tests/services/hdf5-inputs"), "hdf5-inputs")  # make_hdf5_inputs' files
    text = text.replace(os.path.join(build, "bin"), "BIN_DIR")
    text = text.replace(os.path.join(SOURCE, "deploy/scenes") + "/", "")
    text = text.replace(os.path.join(SOURCE, "tests/services") + "/", "")
    text = text.replace(os.path.join(SOURCE, "tests/services/bad-input"), "bad-input")
    text = re.sub(r"/tmp/tmp\.\w+", "out", text)
    text = re.sub(r"127\.0\.0\.1:\d{5}\b", "127.0.0.1:PORT", text)  # ephemeral ports only
    return text


def command_text(command):
    args = list(command)
    if args[0].endswith("expect_failure.sh"):
        args = args[2:]  # the regex
    if args[:2] == ["timeout", "10"]:
        args = args[2:]
    if args[0] == "python3" or args[0].endswith("/python3"):
        args = args[1:]
    return " ".join(a.replace("@OUT@", "out") for a in args)


def message(command, output):
    """The line of the output the test checks: the one its regex matches (expect_failure.sh), or
    what each service logged (bad_peer.py)."""
    if command[0].endswith("expect_failure.sh"):
        regex = re.compile(command[1])
        stderr = output.split("stderr: ", 1)[1] if "stderr: " in output else output
        lines = [line for line in stderr.splitlines() if regex.search(line)]
        return lines[0] if lines else stderr.strip()
    shown = [line.split(": ", 1)[1] for line in output.splitlines()
             if line.startswith(("connection: ", "logged: ", "result: "))]
    return "<br>".join(dict.fromkeys(shown))


def run(test):
    name, case, command = test
    env = dict(os.environ, BAD_INPUT_CASE=case)
    result = subprocess.run(command, capture_output=True, text=True, env=env, timeout=120)
    return name, case, command, result.returncode == 0, result.stdout + result.stderr


def page_rows(page):
    """The (case, command) of each row of the page's table, as the table prints them."""
    rows = []
    with open(page, encoding="utf-8") as f:
        for line in f:
            if not line.startswith("| ") or line.startswith(("| case |", "|---")):
                continue
            cells = re.split(r"(?<!\\)\|", line.strip())[1:-1]
            rows.append((cells[0].strip(), cells[1].strip()))
    return rows


def check(build, page):
    expected = [(case, "`" + shorten(command_text(command), build).replace("|", "\\|") + "`")
                for _, case, command in tests(build)]
    found = page_rows(page)
    missing = [r for r in expected if r not in found]
    extra = [r for r in found if r not in expected]
    for case, command in missing:
        print(f"not in {page}: | {case} | {command} |")
    for case, command in extra:
        print(f"in {page} but not a case: | {case} | {command} |")
    in_order = not missing and not extra and found == expected
    if not missing and not extra and not in_order:
        print(f"{page}: the rows are not in the cases' order")
    print(f"{len(expected)} cases, {len(found)} rows", file=sys.stderr)
    sys.exit(0 if in_order and expected else 1)


def main():
    build = os.path.realpath(sys.argv[1])
    if len(sys.argv) == 4 and sys.argv[2] == "--check":
        check(build, sys.argv[3])
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(run, tests(build)))
    print("| case | command | message it gets |")
    print("|---|---|---|")
    failed = 0
    for name, case, command, passed, output in results:
        text = shorten(message(command, output), build).replace("|", "\\|")
        if not passed:
            failed += 1
            text = "**TEST FAILED**: " + text
        cmd = shorten(command_text(command), build).replace("|", "\\|")
        print(f"| {case} | `{cmd}` | {text} |")
    print(f"\n{len(results)} cases, {failed} failed", file=sys.stderr)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
