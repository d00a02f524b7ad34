// Every response the route tests saw (tests/api/service_fixture.h logs them as JSON lines) against
// the OpenAPI document: the route and method exist, the status is one the operation lists, and a
// JSON body matches the listed schema (JSON Schema 2020-12, the dialect of OpenAPI 3.1); and every
// status the document lists for an operation is among those seen.
// Usage: node validate_responses.mjs api/openapi.json responses.jsonl
import Ajv2020 from "ajv/dist/2020.js";
import { readFile } from "node:fs/promises";

const [openapiPath, logPath] = process.argv.slice(2);
const document = JSON.parse(await readFile(openapiPath, "utf8"));
const ajv = new Ajv2020({ allErrors: true, strict: false });
ajv.addSchema({ $id: "openapi", components: document.components });
const refs = (schema) => JSON.parse(JSON.stringify(schema).replaceAll('"#/components/', '"openapi#/components/'));

const routes = Object.entries(document.paths).map(([template, operations]) => ({
  template, operations,
  pattern: new RegExp("^" + template.replace(/\{[^}]+\}/g, "[^/]+") + "$"),
}));
const validators = new Map();
const failures = new Map();  // one line per kind of failure, with a count
const fail = (key, detail) => {
  const seen = failures.get(key) ?? { count: 0, detail };
  seen.count += 1;
  failures.set(key, seen);
};

const lines = (await readFile(logPath, "utf8")).split("\n").filter((line) => line !== "");
let checked = 0;
const produced = new Set();  // "METHOD /template status" of every response logged
for (const line of lines) {
  const { method, path, status, content_type: type, body } = JSON.parse(line);
  const route = routes.find((r) => r.pattern.test(path));
  if (!route) {
    if (status !== 404 && status !== 405) fail(`${method} ${path}: no such route`, status);
    continue;
  }
  const operation = route.operations[method.toLowerCase()];
  if (!operation) {
    if (status !== 405) fail(`${method} ${route.template}: no such operation`, status);
    continue;
  }
  produced.add(`${method.toUpperCase()} ${route.template} ${status}`);
  const response = operation.responses[String(status)] ?? operation.responses.default;
  if (!response) {
    fail(`${method} ${route.template} ${status}: status not in the document`, body.slice(0, 200));
    continue;
  }
  const resolved = response.$ref ? document.components.responses[response.$ref.split("/").pop()] : response;
  const media = type.split(";")[0].trim();
  const content = resolved.content?.[media];
  if (!content) {
    if (body !== "") fail(`${method} ${route.template} ${status}: ${media} not in the document`, body.slice(0, 200));
    continue;
  }
  if (!media.endsWith("json") || !content.schema) continue;
  const key = `${method} ${route.template} ${status} ${media}`;
  if (!validators.has(key)) validators.set(key, ajv.compile(refs(content.schema)));
  const validate = validators.get(key);
  checked += 1;
  if (!validate(JSON.parse(body))) {
    const errors = validate.errors.map((e) => `${e.instancePath || "/"} ${e.message}`).join("; ");
    fail(`${key}: ${errors}`, body.slice(0, 200));
  }
}
for (const [key, { count, detail }] of failures) console.error(`${key} (${count}×): ${detail}`);
console.log(`${lines.length} responses, ${checked} JSON bodies validated, ${failures.size} kinds of mismatch`);
// Every documented operation × status is produced by a route test, or listed here with the
// reason the log cannot see it. A pair neither produced nor listed fails, and so does a listed
// one a test now produces (take it off the list).
const notLogged = new Map([
  ["POST /v1/sessions/{session_id}/recording 413",
   "the server's body limit answers before the router (tests/server/server_test.cc)"],
]);
const documented = routes.flatMap(({ template, operations }) =>
  Object.entries(operations).filter(([, operation]) => operation?.responses)
    .flatMap(([method, operation]) => Object.keys(operation.responses)
      .map((status) => `${method.toUpperCase()} ${template} ${status}`)));
let unaccounted = 0;
for (const pair of documented) {
  if (produced.has(pair) === notLogged.has(pair)) {
    unaccounted += 1;
    console.error(produced.has(pair) ? `${pair}: produced now, take it off the notLogged list`
                                     : `${pair}: documented, but no route test produces it`);
  }
}
for (const [pair, why] of notLogged) {
  if (!documented.includes(pair)) {
    unaccounted += 1;
    console.error(`${pair}: no longer documented, take it off the notLogged list`);
  } else if (!produced.has(pair)) {
    console.log(`not in the log: ${pair} (${why})`);
  }
}
const producedCount = documented.filter((pair) => produced.has(pair)).length;
console.log(`${producedCount} of ${documented.length} documented operation × status pairs ` +
            "produced and validated");
if (checked === 0) console.error(`${logPath}: no JSON response to validate: was it logged?`);
process.exit(failures.size === 0 && unaccounted === 0 && checked > 0 ? 0 : 1);
