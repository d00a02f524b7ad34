// Every error status the OpenAPI document lists for a route is in the API reference's table of
// statuses (rows "| 4xx | when |", several statuses per row allowed: "| 417, 431 |"). The table
// left README.md for docs/api.md; the test keeps its name.
// Usage: node readme_statuses.mjs api/openapi.json docs/api.md
import { readFile } from "node:fs/promises";

const [openapiPath, referencePath] = process.argv.slice(2);
const document = JSON.parse(await readFile(openapiPath, "utf8"));
const reference = await readFile(referencePath, "utf8");
const documented = new Set();
for (const line of reference.split("\n")) {
  const match = line.match(/^\| ((?:[45]\d\d(?:, )?)+) \|/);
  if (match) for (const status of match[1].split(", ")) documented.add(status);
}
const missing = new Set();
for (const [path, operations] of Object.entries(document.paths)) {
  for (const [method, operation] of Object.entries(operations)) {
    for (const status of Object.keys(operation.responses ?? {})) {
      if (/^[45]/.test(status) && !documented.has(status)) {
        missing.add(`${status} (${method.toUpperCase()} ${path})`);
      }
    }
  }
}
if (missing.size > 0) {
  console.error(`${referencePath}: statuses of ${openapiPath} missing from the table: ${[...missing].join(", ")}`);
  process.exit(1);
}
console.log(`${referencePath}: every error status of ${openapiPath} is in the table (${[...documented].join(", ")})`);
