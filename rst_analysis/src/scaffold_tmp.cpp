// module scaffold; replaced by the module's sources
