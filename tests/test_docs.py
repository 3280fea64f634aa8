"""Documentation references: every `docs/NAME.md §section` cited in the tree exists, and the tree
cites no document outside the repository and no issue numbers."""
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CITATION = re.compile(r"docs/([a-z_]+\.md)((?:,? *(?:and )?§[\w-]+)*)")
FORBIDDEN = re.compile("|".join(("DESIGN" + " §", "REFERENCE" + ' "', r"REFERENCE\.md", r"[Ii]ssues? [0-9]+")))
"""Citations of the design brief or the reference notes (outside the repository), or of issue numbers."""


def _tracked(*patterns: str) -> list[Path]:
    out = subprocess.run(["git", "ls-files", *patterns], cwd=ROOT, capture_output=True, text=True, check=True)
    return [ROOT / name for name in out.stdout.split() if (ROOT / name).is_file()]


def _sections(doc: Path) -> set[str]:
    """The one-word `## Heading`s of a document, lower case (how code cites them)."""
    return {m.group(1).lower() for m in re.finditer(r"^## (\S+)\s*$", doc.read_text(), re.M)}


def test_every_cited_docs_section_exists():
    sections = {doc.name: _sections(doc) for doc in (ROOT / "docs").glob("*.md")}
    missing = []
    for path in _tracked("*.py", "*.md", "Makefile"):
        for number, line in enumerate(path.read_text().splitlines(), 1):
            for match in CITATION.finditer(line):
                doc, cited = match.group(1), re.findall(r"§([\w-]+)", match.group(2))
                if doc not in sections:
                    missing.append(f"{path.relative_to(ROOT)}:{number}: docs/{doc}")
                missing += [f"{path.relative_to(ROOT)}:{number}: docs/{doc} §{s}" for s in cited
                            if doc in sections and s.lower() not in sections[doc]]
    assert not missing, "\n".join(missing)


def test_the_docs_sections_that_code_cites_are_found_by_the_checker():
    assert {"records", "nocs", "frames", "protocols", "metrics"} <= _sections(ROOT / "docs" / "design.md")
    assert CITATION.search("see docs/design.md §symmetry, §errors").group(2).count("§") == 2


def test_nothing_cites_documents_outside_the_repository_or_issue_numbers():
    hits = [f"{path.relative_to(ROOT)}:{number}: {line.strip()[:80]}"
            for path in _tracked("*.py", "*.md", "Makefile", "*.toml", "*.sh")
            if path.name != "test_docs.py"
            for number, line in enumerate(path.read_text().splitlines(), 1) if FORBIDDEN.search(line)]
    assert not hits, "\n".join(hits)


def test_every_command_the_docs_show_is_a_module_of_the_tree():
    docs = [ROOT / "README.md", *(ROOT / "docs").glob("*.md"), *(ROOT / "results").glob("**/README.md"),
            ROOT / "results" / "README.md"]
    missing = sorted({f"{doc.relative_to(ROOT)}: python -m {module}"
                      for doc in docs if doc.is_file()
                      for module in re.findall(r"python -m ([A-Za-z_][\w.]*)", doc.read_text())
                      if not (ROOT / (module.replace(".", "/") + ".py")).is_file()
                      and not (ROOT / module.replace(".", "/") / "__main__.py").is_file()})
    assert not missing, "\n".join(missing)
