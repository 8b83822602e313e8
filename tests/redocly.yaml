# Rules for `redocly lint` of the served OpenAPI document (tests/api). The recommended set,
# except info-license: the project has not chosen its licence yet (see NOTICE for the mesh's).
extends:
  - recommended
rules:
  info-license: off
