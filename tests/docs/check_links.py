#!/usr/bin/env python3
"""check_links.py SOURCE_DIR: every relative link and image of the repository's Markdown files
(git ls-files '*.md') must name a file or folder that exists, and a link's #anchor a heading of
the page it names (GitHub's anchors: lower case, punctuation dropped, spaces as '-'). Links to
other sites are not fetched. Prints each broken link as FILE:LINE: TARGET and exits 1 if any."""
import os
import re
import subprocess
import sys

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
IMG = re.compile(r"<img[^>]*\ssrc=\"([^\"]+)\"")
FENCE = re.compile(r"^\s*```")


def anchors(path, cache={}):
    if path not in cache:
        found, seen, fenced = set(), {}, False
        with open(path, encoding="utf-8") as f:
            for line in f:
                if FENCE.match(line):
                    fenced = not fenced
                if fenced or not line.startswith("#"):
                    continue
                text = line.lstrip("#").strip()
                slug = re.sub(r"[^\w\- ]", "", text.lower()).replace(" ", "-")
                n = seen.get(slug, 0)
                seen[slug] = n + 1
                found.add(slug if n == 0 else f"{slug}-{n}")
        cache[path] = found
    return cache[path]


def links(path):
    fenced = False
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            if FENCE.match(line):
                fenced = not fenced
            if fenced:
                continue
            line = re.sub(r"`[^`]*`", "", line)  # code spans are not links
            for match in list(LINK.finditer(line)) + list(IMG.finditer(line)):
                yield number, match.group(1)


def main():
    root = os.path.realpath(sys.argv[1])
    files = subprocess.run(["git", "-C", root, "ls-files", "*.md"], capture_output=True, text=True,
                           check=True).stdout.split()
    broken = checked = 0
    for name in files:
        page = os.path.join(root, name)
        for number, target in links(page):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
                continue
            checked += 1
            path, _, anchor = target.partition("#")
            resolved = os.path.normpath(os.path.join(os.path.dirname(page), path)) if path else page
            problem = None
            if not os.path.exists(resolved):
                problem = "no such file"
            elif anchor and resolved.endswith(".md") and anchor not in anchors(resolved):
                problem = "no such heading"
            if problem:
                broken += 1
                print(f"{name}:{number}: {target}: {problem}")
    print(f"{checked} links in {len(files)} pages, {broken} broken", file=sys.stderr)
    sys.exit(1 if broken or not checked else 0)


if __name__ == "__main__":
    main()
