// ESLint (tests/package.json installs it): the editor's modules run in browsers, the test and
// benchmark scripts in Node. `script/lint` runs it with clang-format; `script/test` runs that.
import js from './tests/node_modules/@eslint/js/src/index.js';
import globals from './tests/node_modules/globals/index.js';

export default [
  { ignores: ['**/node_modules/**', 'build*/**', 'test-artifacts/**', 'tests/api/typed-client/**'] },
  js.configs.recommended,
  {
    files: ['web/src/**/*.js'],
    languageOptions: { ecmaVersion: 2022, sourceType: 'module', globals: globals.browser },
  },
  {
    files: ['**/*.mjs'],
    languageOptions: { ecmaVersion: 2022, sourceType: 'module', globals: { ...globals.node, ...globals.browser } },
  },
  {
    rules: {
      'no-unused-vars': ['error', { argsIgnorePattern: '^_', caughtErrors: 'none' }],
    },
  },
];
