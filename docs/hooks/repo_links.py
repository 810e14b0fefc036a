"""MkDocs hook: links from a docs page to repository files outside docs/.

A page links to a repository file by its ordinary relative path (`../results/cpu/tables/main.md` from
docs/results.md), the same link that works on GitHub and that tests/test_docs.py checks. MkDocs would warn about
such a link (the target is not a docs file), and `mkdocs build --strict` would fail, so this hook

- fails the build (PluginError naming the page and the link) where the target does not exist in the repository;
- copies an image target into the built site under `_repo/<path>` and points the image there;
- rewrites any other target to `extra.repo_blob_url` + its repository path where mkdocs.yml sets that URL, else to
  the absolute path `/<path>` (which MkDocs' link validation reports at `info` level, not as a broken docs link).

Links inside docs/ (other pages, docs/images/) are left to MkDocs' own validation. Fenced code blocks and inline
code are not rewritten.
"""

import posixpath
import re
from pathlib import Path
from urllib.parse import unquote, urlsplit

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File

# [text](target "title") and ![alt](target): one level of nested brackets in the text (e.g. "[95 % CI]")
INLINE = re.compile(r"(!?)\[((?:[^\[\]\n]|\[[^\[\]\n]*\])*)\]\(\s*(<[^>\n]*>|[^)\s]+)([^)\n]*)\)")
REFERENCE = re.compile(r"^( {0,3}\[[^\]\n]+\]:[ \t]*)(<[^>\n]*>|\S+)(.*)$")
FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".gif", ".svg", ".webp"}
SITE_COPY = "_repo"

_images = {}  # repository path -> File, the images copied into the site


def _repo_root(config):
    return Path(config.config_file_path).resolve().parent


def _outside_target(target, page_src, config):
    """(repository path, anchor) of `target` when it is a relative link that leaves docs/, else None. PluginError
    when it leaves docs/ for a path the repository does not hold."""
    bare = target[1:-1] if target.startswith("<") else target
    parts = urlsplit(bare)
    if parts.scheme or parts.netloc or bare.startswith(("/", "#")) or not parts.path:
        return None
    docs = Path(config.docs_dir).resolve()
    resolved = Path(posixpath.normpath((docs / Path(page_src).parent / unquote(parts.path)).as_posix()))
    if resolved == docs or docs in resolved.parents:
        return None
    root = _repo_root(config)
    where = f"docs/{page_src}: link '{bare}'"
    if not (resolved == root or root in resolved.parents):
        raise PluginError(f"{where} leaves the repository ({resolved})")
    rel = resolved.relative_to(root).as_posix()
    if not resolved.exists():
        raise PluginError(f"{where} points to {rel}, which the repository does not hold")
    return rel, parts.fragment


def _scan(markdown):
    """Yield (kind, match) for each link outside code: 'inline' (INLINE) or 'ref' (REFERENCE), line by line."""
    fence = None
    for number, line in enumerate(markdown.split("\n")):
        m = FENCE.match(line)
        if fence:
            if m and m.group(1)[0] == fence[0] and len(m.group(1)) >= len(fence):
                fence = None
            continue
        if m:
            fence = m.group(1)
            continue
        yield number, line


def _rewrite_line(line, page_src, config, rewrite):
    """`line` with every outside link passed through rewrite(rel, anchor, is_image); a link inside inline code is
    left as it is, a link whose text is code (``[`x.py`](../x.py)``) is rewritten."""
    code = [m.span() for m in re.finditer(r"`+[^`\n]*?`+", line)]

    def inline(m):
        if any(start <= m.start() < end for start, end in code):  # a link shown as code, e.g. `[a](b)`
            return m.group(0)
        found = _outside_target(m.group(3), page_src, config)
        if found is None:
            return m.group(0)
        return f"{m.group(1)}[{m.group(2)}]({rewrite(*found, bool(m.group(1)))}{m.group(4)})"

    line = INLINE.sub(inline, line)
    m = REFERENCE.match(line)
    if m:
        found = _outside_target(m.group(2), page_src, config)
        if found is not None:
            line = m.group(1) + rewrite(*found, Path(found[0]).suffix.lower() in IMAGE_SUFFIXES) + m.group(3)
    return line


def on_files(files, config):
    """Check every page's outside links before any page renders, and add the images among them to the site."""
    _images.clear()
    root = _repo_root(config)

    def collect(rel, anchor, is_image):
        if is_image and rel not in _images:
            _images[rel] = File.generated(config, f"{SITE_COPY}/{rel}", abs_src_path=str(root / rel))
        return rel

    for file in list(files.documentation_pages()):
        for _, line in _scan(file.content_string):
            _rewrite_line(line, file.src_uri, config, collect)
    for image in _images.values():
        files.append(image)
    return files


def on_page_markdown(markdown, page, config, files):
    src = page.file.src_uri
    blob = (config.extra or {}).get("repo_blob_url")

    def rewrite(rel, anchor, is_image):
        if is_image and rel in _images:
            return posixpath.relpath(f"{SITE_COPY}/{rel}", posixpath.dirname(src) or ".")
        url = f"{blob.rstrip('/')}/{rel}" if blob else f"/{rel}"
        return url + (f"#{anchor}" if anchor else "")

    lines = markdown.split("\n")
    for number, line in _scan(markdown):
        lines[number] = _rewrite_line(line, src, config, rewrite)
    return "\n".join(lines)
