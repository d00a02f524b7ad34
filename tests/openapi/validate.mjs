// Validates an OpenAPI document against the official OpenAPI 3.1 JSON schema.
// Usage: node validate.mjs api/openapi.json
import { Validator } from "@seriousme/openapi-schema-validator";
import { readFile } from "node:fs/promises";

const path = process.argv[2];
const document = JSON.parse(await readFile(path, "utf8"));
const validator = new Validator();
const result = await validator.validate(document);
if (validator.version !== "3.1") {
  console.error(`${path}: expected OpenAPI 3.1, found ${validator.version}`);
  process.exit(1);
}
if (!result.valid) {
  console.error(`${path}: not a valid OpenAPI 3.1 document`);
  console.error(JSON.stringify(result.errors, null, 2));
  process.exit(1);
}
console.log(`${path}: valid OpenAPI ${validator.version}`);
