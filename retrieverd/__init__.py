"""The retriever/coordinator daemon; built in a later issue."""
