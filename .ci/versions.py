"""Print the installed version of every dependency pyproject.toml names (extras included).

One line, ``name==version`` each, so a CI log says what the suite was tested with.
"""

import re
import sys
import tomllib
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

project = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["project"]
reqs = list(project["dependencies"])
for extra in project.get("optional-dependencies", {}).values():
    reqs += extra
names = []
for r in reqs:
    name = re.match(r"[A-Za-z0-9_.-]+", r).group(0)
    if name != project["name"] and name not in names:
        names.append(name)
found = []
for n in names:
    try:
        found.append(f"{n}=={version(n)}")
    except PackageNotFoundError:
        found.append(f"{n}: not installed")
print(f"python {sys.version.split()[0]}; " + ", ".join(found))
