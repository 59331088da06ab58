// Run Python under real MicroPython (the npm WebAssembly port) with the firmware on its path.
//
// usage: node tests/firmware/mp_runner.mjs [--heap BYTES] (--file PATH | --code SNIPPET) [--data PATH=FSPATH ...]
//
// Every *.py file under firmware/ is written into MicroPython's filesystem: firmware/palp_fw/**
// as /lib/palp_fw/** (as on a board), top-level firmware/*.py under /. Extra files can be
// written with --data host_path=/fs/path (e.g. golden vectors). The snippet or file runs with
// cwd "/" and sys.path containing "/lib". stdout/stderr of MicroPython go to ours; the exit
// code is 0 when the Python ran to completion, 1 on an uncaught exception, 2 on usage errors.
import fs from "node:fs";
import path from "node:path";
import url from "node:url";

const here = path.dirname(url.fileURLToPath(import.meta.url));
const repo = path.resolve(here, "..", "..");
const pkg = path.join(repo, "node_modules", "@micropython", "micropython-webassembly-pyscript", "micropython.mjs");

function usage(msg) {
  process.stderr.write(`mp_runner: ${msg}\n`);
  process.exit(2);
}

const args = process.argv.slice(2);
let code = null;
let heap = 4 * 1024 * 1024;
const data = [];
for (let i = 0; i < args.length; i++) {
  const a = args[i];
  if (a === "--file") code = fs.readFileSync(args[++i], "utf8");
  else if (a === "--code") code = args[++i];
  else if (a === "--heap") heap = parseInt(args[++i], 10);
  else if (a === "--data") data.push(args[++i]);
  else usage(`unknown argument ${a}`);
}
if (code === null) usage("need --file PATH or --code SNIPPET");
if (!fs.existsSync(pkg)) usage(`MicroPython npm package not found at ${pkg}; run: npm install @micropython/micropython-webassembly-pyscript`);

const { loadMicroPython } = await import(url.pathToFileURL(pkg).href);
const out = (s) => process.stdout.write(s);
const mp = await loadMicroPython({ heapsize: heap, stdout: out, stderr: (s) => process.stderr.write(s), linebuffer: false });

function mkdirs(p) {
  let cur = "";
  for (const part of p.split("/").filter(Boolean)) {
    cur += "/" + part;
    try { mp.FS.mkdir(cur); } catch (e) { /* exists */ }
  }
}

function copyTree(src, dst) {
  mkdirs(dst);
  for (const ent of fs.readdirSync(src, { withFileTypes: true })) {
    if (ent.name === "__pycache__") continue;
    const s = path.join(src, ent.name);
    if (ent.isDirectory()) copyTree(s, dst + "/" + ent.name);
    else if (ent.name.endsWith(".py") || ent.name.endsWith(".json")) mp.FS.writeFile(dst + "/" + ent.name, fs.readFileSync(s));
  }
}

const fw = path.join(repo, "firmware");
copyTree(path.join(fw, "palp_fw"), "/lib/palp_fw");
for (const ent of fs.readdirSync(fw, { withFileTypes: true })) {
  if (ent.isFile() && ent.name.endsWith(".py")) mp.FS.writeFile("/" + ent.name, fs.readFileSync(path.join(fw, ent.name)));
}
for (const d of data) {
  const eq = d.indexOf("=");
  if (eq < 0) usage(`--data needs host_path=/fs/path, got ${d}`);
  const fsPath = d.slice(eq + 1);
  mkdirs(fsPath.slice(0, fsPath.lastIndexOf("/")));
  mp.FS.writeFile(fsPath, fs.readFileSync(d.slice(0, eq)));
}

try {
  mp.runPython("import sys\nif '/lib' not in sys.path: sys.path.append('/lib')\n");
  mp.runPython(code);
} catch (e) {
  process.stderr.write(String(e && e.message ? e.message : e) + "\n");
  process.exit(1);
}
process.exit(0);
