# Rules for `redocly lint` of the served OpenAPI document (tests/api): the recommended set.
extends:
  - recommended
