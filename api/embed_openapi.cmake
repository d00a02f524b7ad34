# Writes the OpenAPI document into a C++ source as a raw string literal.
file(READ "${INPUT}" document)
file(WRITE "${OUTPUT}" "// Generated from api/openapi.json by api/embed_openapi.cmake.\n"
  "#include \"api/routes.h\"\n\nnamespace pedonav::api {\n\n"
  "const std::string& openapi_document() {\n"
  "  static const std::string document = R\"openapi(${document})openapi\";\n"
  "  return document;\n}\n\n}  // namespace pedonav::api\n")
