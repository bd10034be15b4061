// PCG syntax highlighting for CodeMirror: a small stream tokenizer (docs/language.md §2, §4) and
// its colours.
import { HighlightStyle, StreamLanguage, syntaxHighlighting } from "@codemirror/language";
import { tags } from "@lezer/highlight";

const WORD = /^[A-Za-z_][A-Za-z0-9_]*/;
const NUMBER = /^(\d+\.\d*|\.\d+|\d+)([eE][+-]?\d+)?/;
const OPERATOR = /^(\*\*|==|!=|<=|>=|[-+*/%<>=.\\])/;
const ASSIGNMENT_AHEAD = /^\s*=(?!=)/;
const CALL_AHEAD = /^\s*\(/;

const pcgParser = {
  name: "pcg",
  startState: () => ({ depth: 0, statementStart: true, afterPipe: false, afterIn: false }),
  copyState: (state) => ({ ...state }),
  token(stream, state) {
    // A newline outside brackets ends a statement (inside them it is ignored).
    if (stream.sol() && state.depth === 0) {
      state.statementStart = true;
      state.afterIn = false;
    }
    if (stream.eatSpace()) return null;
    const atStart = state.statementStart;
    state.statementStart = false;
    const afterPipe = state.afterPipe;
    state.afterPipe = false;

    if (stream.peek() === "#") {
      stream.skipToEnd();
      state.statementStart = atStart;
      return "comment";
    }
    if (stream.eat('"')) {
      let next;
      while ((next = stream.next()) !== undefined) {
        if (next === "\\") stream.next();
        else if (next === '"') break;
      }
      return "string";
    }
    if (stream.match(NUMBER)) return "number";
    if (stream.match(/^@[A-Za-z_][A-Za-z0-9_]*/)) return "group";
    if (stream.match(WORD)) {
      const word = stream.current();
      if (word === "in" || word === "out") {
        state.afterIn = word === "in";
        return "keyword";
      }
      if (word === "true" || word === "false") return "bool";
      if (word === "and" || word === "or" || word === "not") return "operatorKeyword";
      if (afterPipe || stream.match(CALL_AHEAD, false)) return "nodeName";
      if (state.depth > 0 && stream.match(ASSIGNMENT_AHEAD, false)) return "argName";
      if ((atStart || state.afterIn) && state.depth === 0 && stream.match(ASSIGNMENT_AHEAD, false)) return "definition";
      return "variableName";
    }
    if (stream.match("|>")) {
      state.afterPipe = true;
      return "pipe";
    }
    if (stream.match(OPERATOR)) return "operator";
    const ch = stream.next();
    if (ch === "(" || ch === "[") {
      state.depth += 1;
      return "bracket";
    }
    if (ch === ")" || ch === "]") {
      state.depth = Math.max(0, state.depth - 1);
      return "bracket";
    }
    if (ch === ",") return "separator";
    return null;
  },
  languageData: {
    commentTokens: { line: "#" },
    closeBrackets: { brackets: ["(", "[", '"'] },
  },
  tokenTable: {
    comment: tags.lineComment,
    string: tags.string,
    number: tags.number,
    group: tags.labelName,
    keyword: tags.keyword,
    bool: tags.bool,
    operatorKeyword: tags.operatorKeyword,
    nodeName: tags.function(tags.variableName),
    argName: tags.propertyName,
    definition: tags.definition(tags.variableName),
    variableName: tags.variableName,
    pipe: tags.controlOperator,
    operator: tags.operator,
    bracket: tags.paren,
    separator: tags.separator,
  },
};

export const pcgLanguage = StreamLanguage.define(pcgParser);

const pcgColours = HighlightStyle.define([
  { tag: tags.lineComment, color: "#7f8c98", fontStyle: "italic" },
  { tag: tags.string, color: "#a5d6a7" },
  { tag: tags.number, color: "#f4b66a" },
  { tag: tags.bool, color: "#f4b66a" },
  { tag: tags.labelName, color: "#c792ea" },
  { tag: tags.keyword, color: "#ff7ab2", fontWeight: "bold" },
  { tag: tags.operatorKeyword, color: "#ff7ab2" },
  { tag: tags.function(tags.variableName), color: "#82aaff" },
  { tag: tags.propertyName, color: "#89ddff" },
  { tag: tags.definition(tags.variableName), color: "#ffcb6b" },
  { tag: tags.variableName, color: "#d6deeb" },
  { tag: tags.controlOperator, color: "#ff7ab2", fontWeight: "bold" },
  { tag: tags.operator, color: "#c3cee3" },
  { tag: tags.paren, color: "#9aa5b1" },
]);

export const pcgHighlighting = syntaxHighlighting(pcgColours);
