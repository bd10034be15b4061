// Autocomplete for PCG: node names (and aliases) from the server's node table, the keyword
// arguments of the call the caret is in, the program's own names and the keywords.
import { autocompletion } from "@codemirror/autocomplete";

const WORD_BEFORE = /[A-Za-z_][A-Za-z0-9_]*/;
const LOOKBACK = 4000;
const KEYWORDS = ["in", "out", "true", "false", "and", "or", "not"];
const DEFINITION = /^[ \t]*(?:in[ \t]+)?([A-Za-z_][A-Za-z0-9_]*)[ \t]*=(?!=)/gm;

/** The completion extension; `nodeTable()` returns the current {name -> node} map. */
export function pcgCompletion(nodeTable) {
  return autocompletion({ override: [(context) => complete(context, nodeTable())] });
}

/** {name or alias -> node} from the session's `nodes` list (absent or malformed: empty). */
export function buildNodeTable(nodes) {
  const table = new Map();
  if (!Array.isArray(nodes)) return table;
  for (const node of nodes) {
    if (!node || typeof node.name !== "string") continue;
    table.set(node.name, node);
    for (const alias of node.aliases || []) if (!table.has(alias)) table.set(alias, { ...node, aliasOf: node.name, name: alias });
  }
  return table;
}

function complete(context, table) {
  const word = context.matchBefore(WORD_BEFORE);
  if (!word && !context.explicit) return null;
  const from = word ? word.from : context.pos;
  const before = stripStringsAndComments(context.state.sliceDoc(Math.max(0, from - LOOKBACK), from));
  if (before === null) return null; // inside a string or a comment

  const options = [];
  const call = enclosingCall(before);
  if (call && /[(,]\s*$/.test(before) && table.has(call)) {
    for (const input of table.get(call).inputs || []) {
      options.push({
        label: `${input.name}=`,
        type: "property",
        detail: input.default === undefined || input.default === null ? input.type : `${input.type} = ${formatDefault(input.default)}`,
        boost: 10,
      });
    }
  }
  for (const [name, node] of table) {
    options.push({
      label: name,
      type: "function",
      detail: node.aliasOf ? `alias of ${node.aliasOf}` : signature(node),
      info: node.doc || undefined,
    });
  }
  for (const name of definedNames(context.state.doc.toString())) options.push({ label: name, type: "variable" });
  for (const keyword of KEYWORDS) options.push({ label: keyword, type: "keyword", boost: -5 });
  return { from, options, validFor: /^[A-Za-z_][A-Za-z0-9_]*$/ };
}

/**
 * `text` with string contents and comments blanked, so brackets inside them do not count; null when
 * `text` ends inside a string or a comment.
 */
function stripStringsAndComments(text) {
  const lines = text.split("\n");
  for (let i = 0; i < lines.length; i++) {
    let out = "";
    let inString = false;
    const line = lines[i];
    for (let j = 0; j < line.length; j++) {
      const ch = line[j];
      if (inString) {
        if (ch === "\\") j++;
        else if (ch === '"') inString = false;
        continue;
      }
      if (ch === "#") {
        if (i === lines.length - 1) return null;
        break;
      }
      if (ch === '"') {
        inString = true;
        out += '""';
        continue;
      }
      out += ch;
    }
    if (inString && i === lines.length - 1) return null;
    lines[i] = out;
  }
  return lines.join("\n");
}

/** The node name of the innermost unclosed call `name(` at the end of `text`, or null. */
function enclosingCall(text) {
  let depth = 0;
  for (let i = text.length - 1; i >= 0; i--) {
    const ch = text[i];
    if (ch === ")" || ch === "]") depth++;
    else if (ch === "[") {
      if (depth === 0) return null;
      depth--;
    } else if (ch === "(") {
      if (depth === 0) {
        const name = /([A-Za-z_][A-Za-z0-9_]*)\s*$/.exec(text.slice(0, i));
        return name ? name[1] : null;
      }
      depth--;
    }
  }
  return null;
}

function definedNames(text) {
  const names = new Set();
  for (const match of text.matchAll(DEFINITION)) if (!KEYWORDS.includes(match[1])) names.add(match[1]);
  return names;
}

function signature(node) {
  const inputs = (node.inputs || []).map((input) => input.name);
  return `(${inputs.join(", ")})`;
}

function formatDefault(value) {
  if (Array.isArray(value)) return `(${value.join(", ")})`;
  return typeof value === "string" ? value : JSON.stringify(value);
}
