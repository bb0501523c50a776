#!/usr/bin/python3
"""Every shell command of README.md and docs/guide/*.md runs (ctest doc_commands, label docs).

The fenced blocks of those pages follow one rule: every fence names its language. `sh` and `bash`
blocks are commands. In a `console` block the lines starting with `$ ` are commands and the rest
is their output, each line of which the command must print (a line `...` stands for lines left
out, a line ending in `...` for the rest of its line). `text` blocks are output and never run;
`python` and `yaml` blocks are not shell. An unnamed fence fails the test.

Each page runs in a fresh directory of its own holding copies of configs/, scripts/ and data/,
build/chute-sim (a symlink to CHUTE_BIN) and an empty out/, its commands in document order in one
bash (so a later command reads an earlier one's files and shell variables), with `python3`
meaning /usr/bin/python3. A command fails the test when its exit code is not 0, or not the one its
marker names; a page fails when its commands write, change or remove anything outside out/ (the
copies stand for the repository). A marker is the last part of the command's trailing comment
(the comment itself, or what follows its last `; `):

  exit N          the command is expected to exit with code N, exactly
  quick-in-test   a single `build/chute-sim run ...`; the test appends QUICK_RUN to it
  long: run by P  not run here; P (from the repository's top) must exist and either hold the
                  command verbatim in a line that is not a comment, or be the script the command
                  runs, naming each of the command's --options

usage: test_doc_commands.py WORKDIR [PAGE ...]   (CHUTE_BIN: the chute-sim binary; default: every page)
"""
import concurrent.futures
import glob
import os
import re
import shutil
import signal
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
BINARY = os.path.abspath(os.environ.get("CHUTE_BIN") or os.path.join(REPO, "build", "chute-sim"))

QUICK_RUN = "--set integration.end_time=2"
RUN_LANGUAGES = {"sh", "bash"}
KNOWN_LANGUAGES = RUN_LANGUAGES | {"console", "text", "python", "yaml"}
COPIED_FOLDERS = ("configs", "scripts", "data")
PAGE_TIMEOUT_S = 400
HARNESS = ".harness"   # in each page's directory: the script, exit codes and output of its commands

FENCE = re.compile(r"^\s*```(\S*)\s*$")
HEREDOC = re.compile(r"<<-?\s*['\"]?(\w+)['\"]?")
OPENS = re.compile(r"(?:^|[;&|]\s*|\bthen\s+|\bdo\s+)(for|while|until|if|case)\b")
CLOSES = re.compile(r"(?:^|[;&|]\s*)(done|fi|esac)\b")


class Command:
    def __init__(self, page, line, text, quoted_output=()):
        self.page, self.line = page, line
        self.quoted_output = list(quoted_output)
        self.body, comment = split_comment(text)
        marker = comment.split("; ")[-1].strip() if comment else ""
        self.expected_exit = 0
        self.long_by = None
        self.quick = False
        if m := re.fullmatch(r"exit (\d+)", marker):
            self.expected_exit = int(m.group(1))
        elif m := re.fullmatch(r"long: run by (\S+)", marker):
            self.long_by = m.group(1)
        elif marker == "quick-in-test":
            self.quick = True

    def where(self):
        return f"{self.page}:{self.line}"


def split_comment(text):
    """The command without its trailing comment on the last line, and that comment."""
    lines = text.split("\n")
    last = lines[-1]
    quote = None
    for i, ch in enumerate(last):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or last[i - 1].isspace()):
            lines[-1] = last[:i].rstrip()
            return "\n".join(lines).rstrip(), last[i + 1:].strip()
    return text.rstrip(), ""


def fenced_blocks(page):
    """(language, first line number, lines) of every fenced block; an unnamed fence is an error."""
    blocks, errors = [], []
    with open(os.path.join(REPO, page), encoding="utf-8") as f:
        lines = f.read().split("\n")
    k = 0
    while k < len(lines):
        m = FENCE.match(lines[k])
        if not m:
            k += 1
            continue
        language, start = m.group(1), k + 1
        if language not in KNOWN_LANGUAGES:
            errors.append(f"{page}:{start}: fence without a known language ({language or 'none'}):"
                          f" name it {', '.join(sorted(KNOWN_LANGUAGES))}")
        end = k + 1
        while end < len(lines) and not FENCE.match(lines[end]):
            end += 1
        blocks.append((language, start + 1, lines[k + 1:end]))
        k = end + 1
    return blocks, errors


def shell_commands(first_line, lines):
    """Split a block into commands: joins continued lines, here-documents and compound commands."""
    commands, k = [], 0
    while k < len(lines):
        if not lines[k].strip() or lines[k].lstrip().startswith("#"):
            k += 1
            continue
        start, text, depth = k, [], 0
        while k < len(lines):
            line = lines[k]
            text.append(line)
            k += 1
            if m := HEREDOC.search(line):
                while k < len(lines) and lines[k].strip() != m.group(1):
                    text.append(lines[k])
                    k += 1
                if k < len(lines):
                    text.append(lines[k])
                    k += 1
            code = split_comment(line)[0]
            depth += len(OPENS.findall(code)) - len(CLOSES.findall(code))
            if not code.endswith("\\") and depth <= 0:
                break
        commands.append((first_line + start, "\n".join(text)))
    return commands


def console_commands(first_line, lines):
    """(line, command, quoted output lines) of the `$ ` lines of a console block."""
    commands = []
    for k, line in enumerate(lines):
        if line.startswith("$ "):
            commands.append((first_line + k, line[2:], []))
        elif commands:
            commands[-1][2].append(line)
    return commands


def missing_output(quoted, printed):
    """The quoted lines that the command did not print."""
    missing = []
    for line in quoted:
        if line.strip() == "...":
            continue
        if line.endswith("..."):
            if not any(p.startswith(line[:-3]) for p in printed):
                missing.append(line)
        elif line not in printed:
            missing.append(line)
    return missing


def page_commands(page):
    blocks, errors = fenced_blocks(page)
    commands = []
    for language, first_line, lines in blocks:
        if language in RUN_LANGUAGES:
            commands += [Command(page, n, text) for n, text in shell_commands(first_line, lines)]
        elif language == "console":
            commands += [Command(page, n, text, out) for n, text, out in console_commands(first_line, lines)]
    return commands, errors


def long_mark_problem(command):
    """None when the `long: run by` mark holds, else what is wrong with it."""
    path = os.path.join(REPO, command.long_by)
    if not os.path.isfile(path):
        return f"{command.where()}: marked long, run by {command.long_by}, which does not exist"
    with open(path, encoding="utf-8") as f:
        script = f.read()
    code_lines = [ln for ln in script.split("\n") if not ln.lstrip().startswith("#")]
    if any(command.body in ln for ln in code_lines):
        return None
    words = command.body.split()
    runs_it = command.long_by in words[:2] and words[0] in (command.long_by, "bash", "/usr/bin/python3")
    missing = [w for w in words if w.startswith("--") and w.split("=")[0] not in script]
    if runs_it and not missing:
        return None
    return (f"{command.where()}: marked long, run by {command.long_by}, which neither holds"
            f" `{command.body}` nor is the script it runs with {missing or 'its options'}")


def quick_body(command):
    if not command.body.startswith("build/chute-sim run ") or re.search(r"[|;&\n]", command.body):
        raise SystemExit(f"{command.where()}: quick-in-test marks a single build/chute-sim run only")
    return f"{command.body} {QUICK_RUN}"


def page_script(commands, status_path):
    parts = [f'exec 3>"{status_path}"']
    for k, command in enumerate(commands):
        body = quick_body(command) if command.quick else command.body
        parts.append(f"echo '+++ [{k}] {command.where()}'; echo '+++ [{k}] {command.where()}' >&2")
        parts.append(body)
        parts.append(f'echo "{k} $?" >&3')
    return "\n".join(parts) + "\n"


def fresh_directory(root, page):
    work = os.path.join(root, page.replace("/", "_"))
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(os.path.join(work, "build"))
    os.makedirs(os.path.join(work, "out"))
    os.symlink(BINARY, os.path.join(work, "build", "chute-sim"))
    for folder in COPIED_FOLDERS:
        shutil.copytree(os.path.join(REPO, folder), os.path.join(work, folder),
                        symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
    bin_dir = os.path.join(work, HARNESS, "bin")
    os.makedirs(bin_dir)
    os.symlink("/usr/bin/python3", os.path.join(bin_dir, "python3"))
    return work, bin_dir


def tree_state(work):
    """Every path under WORK but out/ and the harness's own with its size and modification time."""
    state = {}
    for folder, dirs, files in os.walk(work):
        if folder == work:
            dirs[:] = [d for d in dirs if d not in ("out", HARNESS)]
        for name in files + dirs:
            path = os.path.join(folder, name)
            st = os.lstat(path)
            state[os.path.relpath(path, work)] = (st.st_size, st.st_mtime_ns)
    return state


def changed_outside_out(before, after):
    return sorted(p for p in before.keys() | after.keys() if before.get(p) != after.get(p))


def run_page(root, page, commands):
    """Runs a page's commands; returns (failure lines, seconds)."""
    work, bin_dir = fresh_directory(root, page)
    status_path = os.path.join(work, HARNESS, "exit-codes")
    script_path = os.path.join(work, HARNESS, "commands.sh")
    with open(script_path, "w", encoding="utf-8") as f:
        f.write(page_script(commands, status_path))
    before = tree_state(work)
    env = dict(os.environ, PATH=bin_dir + os.pathsep + os.environ["PATH"], CHUTE_BIN=BINARY,
               PYTHONDONTWRITEBYTECODE="1")
    started = time.monotonic()
    streams = run_script(script_path, work, env)
    seconds = time.monotonic() - started
    after = tree_state(work)
    with open(os.path.join(work, HARNESS, "output.log"), "w", encoding="utf-8") as f:
        f.write("".join(streams))
    with open(status_path, encoding="utf-8") as f:
        codes = dict(tuple(map(int, ln.split())) for ln in f if ln.strip())
    failures = [f"{page}: its commands wrote, changed or removed {path}, outside out/"
                for path in changed_outside_out(before, after)]
    for k, command in enumerate(commands):
        code = codes.get(k)
        printed = [ln for stream in streams for ln in command_output(stream, k)]
        if code != command.expected_exit:
            failures.append(f"{command.where()}: exit code {code} (expected {command.expected_exit}):"
                            f" {command.body}\n    " + "\n    ".join(printed[-30:]))
        if missing := missing_output(command.quoted_output, printed):
            failures.append(f"{command.where()}: the page quotes output the command did not print:"
                            f" {command.body}\n    quoted: " + "\n    quoted: ".join(missing)
                            + "\n    printed: " + "\n    printed: ".join(printed[-30:]))
    return failures, seconds


def run_script(script_path, work, env):
    """(stdout, stderr) of the page's script; on a timeout its whole process group is killed."""
    shell = subprocess.Popen(["bash", script_path], cwd=work, env=env, stdin=subprocess.DEVNULL,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             start_new_session=True)
    try:
        return shell.communicate(timeout=PAGE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(shell.pid, signal.SIGKILL)
        out, err = shell.communicate()
        return out, f"{err}\ntimed out after {PAGE_TIMEOUT_S} s"


def command_output(stream, k):
    """The lines command k printed on one stream (between its marker line and the next)."""
    lines, inside = [], False
    for line in stream.split("\n"):
        if line.startswith("+++ ["):
            inside = line.startswith(f"+++ [{k}] ")
        elif inside:
            lines.append(line)
    return lines


def main():
    if len(sys.argv) < 2:
        raise SystemExit(__doc__.split("usage: ")[-1])
    root = os.path.abspath(sys.argv[1])
    os.makedirs(root, exist_ok=True)
    guide = sorted(os.path.relpath(p, REPO) for p in glob.glob(os.path.join(REPO, "docs/guide/*.md")))
    pages = sys.argv[2:] or ["README.md"] + guide
    problems, runnable = [], {}
    for page in pages:
        commands, errors = page_commands(page)
        problems += errors
        problems += [p for c in commands if c.long_by and (p := long_mark_problem(c))]
        runnable[page] = [c for c in commands if not c.long_by]
        long_count = len(commands) - len(runnable[page])
        print(f"{page}: {len(runnable[page])} commands to run, {long_count} marked long")
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        results = {page: pool.submit(run_page, root, page, cmds) for page, cmds in runnable.items() if cmds}
        for page, future in results.items():
            failures, seconds = future.result()
            print(f"{page}: ran in {seconds:.0f} s, {len(failures)} failed")
            problems += failures
    for problem in problems:
        print("FAIL " + problem)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
