"""`pcgc serve`: the interactive editor (docs/editor.md).

workspace  which files the page may read and write
frames     a mesh and its curves as the binary geometry frame, and only what changed
session    one page's live program: compile, set, format, set-as-defaults
llm_jobs   Generate and Edit as cancellable child processes running `pcgc generate`'s code
guard      the token, Host and Origin checks every request passes
editor     what a server was opened on and what its pages share (the compute thread)
app        the Starlette application: the HTTP routes
page       one page's WebSocket: the queue, coalescing, LLM jobs, the file watch
errors     the one-diagnostic refusals
completions the node table as the code pane completes it
run        uvicorn on 127.0.0.1, the URL with its token, a busy port as a diagnostic
"""
