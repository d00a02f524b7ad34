// Checks eval/manifest.schema.json: it compiles as JSON Schema 2020-12, accepts the manifests
// given as good and rejects the ones given as bad (each with the path and message ajv reports).
// Usage: node validate_manifest.mjs SCHEMA --good FILE... --bad FILE...
import Ajv2020 from "ajv/dist/2020.js";
import { readFile } from "node:fs/promises";

const [schemaPath, ...rest] = process.argv.slice(2);
const schema = JSON.parse(await readFile(schemaPath, "utf8"));
const validate = new Ajv2020({ allErrors: true, strict: true, strictRequired: false }).compile(schema);
let expectValid = true;
let failures = 0;
for (const arg of rest) {
  if (arg === "--good" || arg === "--bad") {
    expectValid = arg === "--good";
    continue;
  }
  const valid = validate(JSON.parse(await readFile(arg, "utf8")));
  const errors = (validate.errors ?? []).map((e) => `${e.instancePath || "/"} ${e.message}`);
  if (valid !== expectValid) {
    failures += 1;
    console.error(`${arg}: expected ${expectValid ? "valid" : "invalid"}; ${errors.join("; ")}`);
  } else {
    console.log(`${arg}: ${valid ? "valid" : `invalid as expected (${errors[0]})`}`);
  }
}
process.exit(failures === 0 ? 0 : 1);
