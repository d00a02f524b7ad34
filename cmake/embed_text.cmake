# Writes a text file (a JSON document) into a C++ source as a raw string literal returned by
# `const std::string& NAMESPACE::FUNCTION()`, declared in HEADER.
# cmake -DINPUT=doc.json -DOUTPUT=doc.cc -DHEADER=api/routes.h -DNAMESPACE=pedonav::api
#       -DFUNCTION=openapi_document -P embed_text.cmake
file(READ "${INPUT}" document)
file(WRITE "${OUTPUT}" "// Generated from ${INPUT} by cmake/embed_text.cmake.\n"
  "#include \"${HEADER}\"\n\nnamespace ${NAMESPACE} {\n\n"
  "const std::string& ${FUNCTION}() {\n"
  "  static const std::string document = R\"embedded(${document})embedded\";\n"
  "  return document;\n}\n\n}  // namespace ${NAMESPACE}\n")
