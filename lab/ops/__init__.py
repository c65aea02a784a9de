"""Operations: the deploy files run for real, certificates, network namespaces."""
