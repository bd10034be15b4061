"""`pcgc serve`: the interactive editor (docs/editor.md).

workspace  which files the page may read and write
frames     a mesh and its curves as the binary geometry frame, and only what changed
session    one page's live program: compile, set, format, set-as-defaults
llm_jobs   Generate and Edit as cancellable child processes running `pcgc generate`'s code
guard      the token, Host and Origin checks every request passes
app        the Starlette application: HTTP routes and the WebSocket
run        uvicorn on 127.0.0.1, the URL with its token, a busy port as a diagnostic
"""
