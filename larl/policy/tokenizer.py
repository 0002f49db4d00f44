"""The prompt tokenizer: Hugging Face ``tokenizers`` plus the model's chat template (jinja2).

The same token ids and chat text as ``transformers``' tokenizer (a test checks both), without
importing ``transformers``, which alone costs seconds at every start.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch


class PromptTokenizer:
    """Encodes prompt text (no special tokens added) and renders the chat template."""

    def __init__(self, tokenizer_file: Path, chat_template: str, pad_token: str, special: dict[str, str]) -> None:
        from tokenizers import Tokenizer

        self._tokenizer = Tokenizer.from_file(str(tokenizer_file))
        pad_id = self._tokenizer.token_to_id(pad_token)
        if pad_id is None:
            raise ValueError(f"pad token {pad_token!r} is not in {tokenizer_file}")
        self.pad_id = pad_id
        self.chat_template = chat_template
        self.special = special

    @classmethod
    def from_dir(cls, directory: Path) -> PromptTokenizer:
        """From a Hugging Face tokenizer directory (``tokenizer.json``, ``tokenizer_config.json``
        and the chat template in ``chat_template.jinja`` or in the config)."""
        tokenizer_file, config_file = directory / "tokenizer.json", directory / "tokenizer_config.json"
        if not tokenizer_file.is_file() or not config_file.is_file():
            raise FileNotFoundError(f"{directory} has no tokenizer (needs tokenizer.json and tokenizer_config.json)")
        config = json.loads(config_file.read_text())
        template_file = directory / "chat_template.jinja"
        template = template_file.read_text() if template_file.is_file() else config.get("chat_template")
        if not template:
            raise ValueError(f"{directory} has no chat template")

        def token(name: str) -> str | None:
            value = config.get(name)
            return value.get("content") if isinstance(value, dict) else value

        special = {name: token(name) for name in ("bos_token", "eos_token") if token(name)}
        return cls(tokenizer_file, template, token("pad_token") or token("eos_token"), special)

    def encode(self, text: str) -> list[int]:
        return self._tokenizer.encode(text, add_special_tokens=False).ids

    def batch(self, texts: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
        """Right-padded token ids (B, T) and the index of each text's last token (B,)."""
        encoded = [self.encode(text) for text in texts]
        width = max(len(ids) for ids in encoded)
        ids = torch.full((len(encoded), width), self.pad_id, dtype=torch.long)
        for row, tokens in enumerate(encoded):
            ids[row, :len(tokens)] = torch.tensor(tokens)
        return ids, torch.tensor([len(tokens) - 1 for tokens in encoded])

    def apply_chat_template(self, messages: list[dict[str, str]], add_generation_prompt: bool = True) -> str:
        """The chat text, rendered as ``transformers`` does (sandboxed jinja2, trimmed blocks)."""
        from jinja2.exceptions import TemplateError
        from jinja2.sandbox import ImmutableSandboxedEnvironment

        def raise_exception(message: str):
            raise TemplateError(message)

        environment = ImmutableSandboxedEnvironment(trim_blocks=True, lstrip_blocks=True)
        environment.globals["raise_exception"] = raise_exception
        environment.filters["tojson"] = lambda value, indent=None: json.dumps(value, ensure_ascii=False, indent=indent)
        return environment.from_string(self.chat_template).render(
            messages=messages, add_generation_prompt=add_generation_prompt, **self.special)
