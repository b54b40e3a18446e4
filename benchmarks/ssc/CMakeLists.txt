# Created with content by the issue that builds this component.
