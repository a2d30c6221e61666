"""Process plumbing every role's command shares, and nothing else: logging, signals and
parent watch, the Zenoh command-line flags. Roles import it; it imports only ``models``
(and Zenoh), never a role, a simulator, ``qi`` or Textual."""
