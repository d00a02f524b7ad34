// Every relative link of the given Markdown files names a file that exists, and every #anchor a
// heading (GitHub's slug) or an <a id> of the file it points into; the first file, the README,
// is at most --max-lines lines (a front page, the depth in docs/).
// Usage: node links.mjs --max-lines 250 README.md docs/*.md deploy/README.md
import { existsSync, readFileSync } from "node:fs";
import { dirname, resolve } from "node:path";

const args = process.argv.slice(2);
const maxLines = args[0] === "--max-lines" ? Number(args[1]) : Infinity;
const files = args[0] === "--max-lines" ? args.slice(2) : args;

// GitHub's heading ids: lower case, punctuation dropped (letters, digits, spaces, - and _ kept),
// spaces to hyphens.
const slug = (heading) =>
  heading.toLowerCase().replace(/[^\p{L}\p{N} _-]/gu, "").replace(/ /g, "-");

function anchorsOf(path) {
  const text = readFileSync(path, "utf8").replace(/```[\s\S]*?```/g, "");
  const anchors = new Set();
  for (const match of text.matchAll(/^#{1,6} (.+)$/gm)) anchors.add(slug(match[1].trim()));
  for (const match of text.matchAll(/<a id="([^"]+)">/g)) anchors.add(match[1]);
  return anchors;
}

const problems = [];
let links = 0;
for (const file of files) {
  const text = readFileSync(file, "utf8");
  if (file === files[0]) {
    const lines = text.split("\n").length - (text.endsWith("\n") ? 1 : 0);
    if (lines > maxLines) problems.push(`${file}: ${lines} lines, more than ${maxLines}`);
  }
  const prose = text.replace(/```[\s\S]*?```/g, "");
  for (const match of prose.matchAll(/\]\(([^)\s]+)\)/g)) {
    const target = match[1];
    if (/^[a-z]+:/.test(target)) continue;  // https:, mailto:
    links += 1;
    const [pathPart, anchor] = target.split("#");
    const path = pathPart === "" ? file : resolve(dirname(file), pathPart);
    if (!existsSync(path)) {
      problems.push(`${file}: link ${target}: no file ${pathPart}`);
    } else if (anchor !== undefined && path.endsWith(".md") && !anchorsOf(path).has(anchor)) {
      problems.push(`${file}: link ${target}: no heading #${anchor} in ${pathPart || file}`);
    }
  }
}
if (problems.length > 0) {
  console.error(problems.join("\n"));
  process.exit(1);
}
console.log(`${files.length} files, ${links} relative links, all resolve`);
