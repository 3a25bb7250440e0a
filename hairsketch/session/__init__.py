"""Sessions: operations, the undoable log, `.hairsession` files and the autosave journal."""
